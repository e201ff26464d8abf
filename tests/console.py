"""Shared test helper: the installed ``wbosc`` console script."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest


def wbosc_executable() -> str:
    """Path of the ``wbosc`` script next to this Python, or on PATH; skip the test without it."""
    candidate = Path(sys.executable).parent / "wbosc"
    if candidate.is_file():
        return str(candidate)
    found = shutil.which("wbosc")
    if found is None:
        pytest.skip("the wbosc console script is not installed (pip install -e .)")
    return found
