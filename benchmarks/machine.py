"""The machine line every benchmark prints (shared by the scripts of this folder)."""

from __future__ import annotations

import os
import platform

import numpy as np


def describe(extra: str = "") -> str:
    """CPU model, logical CPUs, OS, Python and numpy versions, then ``extra``."""
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} logical CPUs; {platform.platform()}; Python "
            f"{platform.python_version()}, numpy {np.__version__}{extra}")
