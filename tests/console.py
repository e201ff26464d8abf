"""Shared test helper: the ``wbosc`` command line, run through this interpreter.

Tests run the CLI as ``python -m wbosc.gui.cli`` (the module the ``wbosc`` console script calls),
so they never depend on where pip put the script or on ``PATH``; ``test_skill_cli.py`` checks the
installed script itself once.
"""

from __future__ import annotations

import sys

#: The argv prefix that runs ``wbosc`` with this interpreter.
WBOSC = (sys.executable, "-m", "wbosc.gui.cli")

