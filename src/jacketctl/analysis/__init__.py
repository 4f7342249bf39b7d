"""Exact analysis of the delayed loop: the delay margin and characteristic roots
(:mod:`.margin`).

Imports numpy and scipy only; may import :mod:`jacketctl.io`.
"""
