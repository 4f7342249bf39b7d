"""The physical model: the platform (eqs. (1)-(4)), presets, wave kinematics and Morison
loading, sea spectra and the force models the kernel evaluates.

Imports numpy (and tomllib) only; may import :mod:`jacketctl.io`.
"""
