"""The compiled-kernel cache never runs stale code: a kernel calling a kernel of another module is
compiled again when only that other module changes (numba's own cache checks only the caller's
file). Real numba compiles, in fresh interpreters, on a package written here."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest

from wbosc.controller.kernel_cache import KEEP, use_kernel_cache

INNER = "from numba import njit\n\n\n@njit(cache=True)\ndef value():\n    return {}\n"
OUTER = ("from numba import njit\n\nfrom pkg.inner import value\n\n\n@njit(cache=True)\ndef read():\n"
         "    return value()\n")
READ = """\
import sys
from pathlib import Path
import numba
root = Path(sys.argv[1])
sys.path.insert(0, str(root))
if sys.argv[2] == "digest":
    from wbosc.controller.kernel_cache import use_kernel_cache
    use_kernel_cache([root / "pkg"], root=root / "cache")
else:
    numba.config.CACHE_DIR = str(root / "plain")
from pkg.outer import read
print(read())
"""


def _package(root: Path) -> Path:
    package = root / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "inner.py").write_text(INNER.format(1))
    (package / "outer.py").write_text(OUTER)
    (package / "notes.py").write_text("NOTE = 'no kernels here'\n")
    (root / "read.py").write_text(READ)
    return package


def _read(root: Path, mode: str) -> int:
    done = subprocess.run([sys.executable, str(root / "read.py"), str(root), mode], capture_output=True, text=True,
                          timeout=120, check=True)
    return int(done.stdout.split()[-1])


def _edit_inner(package: Path, value: int) -> None:
    inner = package / "inner.py"
    before = inner.stat().st_mtime_ns
    inner.write_text(INNER.format(value))
    os.utime(inner, ns=(before + 10**9, before + 10**9))  # a later stamp even on a coarse clock


def test_an_edit_of_a_called_kernel_is_compiled_in_and_plain_numba_misses_it(tmp_path: Path) -> None:
    package = _package(tmp_path)
    assert _read(tmp_path, "plain") == 1 and _read(tmp_path, "digest") == 1
    _edit_inner(package, 2)
    assert _read(tmp_path, "plain") == 1  # numba's own cache: the caller's file is unchanged, stale code runs
    assert _read(tmp_path, "digest") == 2  # the folder named after the kernel sources: compiled again


def test_the_folder_changes_with_kernel_modules_only_and_old_ones_are_pruned(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)  # this process's kernels: put back after
    package = _package(tmp_path)
    cache = tmp_path / "cache"
    first = use_kernel_cache([package], root=cache)
    (package / "notes.py").write_text("NOTE = 'edited, still no kernels'\n")
    assert use_kernel_cache([package], root=cache) == first  # nothing to compile again
    folders = [first]
    for value in range(2, KEEP + 3):
        _edit_inner(package, value)
        folders.append(use_kernel_cache([package], root=cache))
        os.utime(folders[-2], ns=(value * 10**9,) * 2)  # the ones before it used in this order, long ago
    assert len(set(folders)) == len(folders) and all(f.name.startswith("pkg-") for f in folders)
    assert sorted(cache.iterdir()) == sorted(folders[-KEEP:])  # the least recently used removed
