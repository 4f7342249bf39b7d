"""The test tree mirrors the package's layers (tests/model, tests/analysis, ...); the shared
helpers next to this file (``cli_run``) are importable from every folder."""

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
