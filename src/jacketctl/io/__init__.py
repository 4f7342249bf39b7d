"""Input and output (the lowest layer): design files and ``--gain`` parsing, strict JSON,
reports and figures, provenance (library versions, code hash), solver-output and Ctrl-C
handling.

Imports nothing else of jacketctl; importing this package imports no module of it.
"""
