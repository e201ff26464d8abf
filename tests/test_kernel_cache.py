"""The compiled-kernel cache never runs stale code: a kernel calling a kernel of another module is
compiled again when only that other module changes (numba's own cache checks only the caller's
file). Real numba compiles, in fresh interpreters, on a package written here."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from wbosc.controller.kernel_cache import KEEP, kernel_folder, use_folder

INNER = "from {njit}\n\n\n@njit(cache=True)\ndef value():\n    return {value}\n"
OUTER = "from {njit}\n\nfrom pkg.inner import value\n\n\n@njit(cache=True)\ndef read():\n    return value()\n"
READ = """\
import os
import sys
from pathlib import Path
import numba
root = Path(sys.argv[1])
sys.path.insert(0, str(root))
if sys.argv[2] == "digest":  # the package's kernels declared with wbosc's njit, cached under root / "cache"
    os.environ["NUMBA_CACHE_DIR"] = str(root / "cache")
    from wbosc.controller.kernel_cache import register_layer
    register_layer("pkg", [root / "pkg"])
    import pkg.outer as outer
else:
    numba.config.CACHE_DIR = str(root / "plain")
    import plain.outer as outer
read = outer.read
print(read())
"""


WBOSC_NJIT, NUMBA_NJIT = "wbosc.controller.kernel_cache import njit", "numba import njit"


def _package(root: Path, name: str = "pkg", njit: str = WBOSC_NJIT) -> Path:
    """A package ``name`` whose ``outer.read`` kernel calls ``inner.value`` (returning 1)."""
    package = root / name
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "inner.py").write_text(INNER.format(njit=njit, value=1))
    (package / "outer.py").write_text(OUTER.format(njit=njit).replace("pkg.", f"{name}."))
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
    inner.write_text(inner.read_text().replace(f"return {value - 1}", f"return {value}"))
    os.utime(inner, ns=(before + 10**9, before + 10**9))  # a later stamp even on a coarse clock


def test_an_edit_of_a_called_kernel_is_compiled_in_and_plain_numba_misses_it(tmp_path: Path) -> None:
    package, plain = _package(tmp_path), _package(tmp_path, "plain", NUMBA_NJIT)
    assert _read(tmp_path, "plain") == 1 and _read(tmp_path, "digest") == 1
    _edit_inner(package, 2)
    _edit_inner(plain, 2)
    assert _read(tmp_path, "plain") == 1  # numba's own cache: the caller's file is unchanged, stale code runs
    assert _read(tmp_path, "digest") == 2  # the folder named after the kernel sources: compiled again


def test_the_folder_changes_with_kernel_modules_only_and_old_ones_are_pruned(tmp_path: Path) -> None:
    package = _package(tmp_path)
    cache = tmp_path / "cache"
    first = use_folder([package], "pkg", root=cache)
    (package / "notes.py").write_text("NOTE = 'edited, still no kernels'\n")
    assert use_folder([package], "pkg", root=cache) == first  # nothing to compile again
    folders = [first]
    for value in range(2, KEEP + 3):
        _edit_inner(package, value)
        folders.append(use_folder([package], "pkg", root=cache))
        os.utime(folders[-2], ns=(value * 10**9,) * 2)  # the ones before it used in this order, long ago
    assert len(set(folders)) == len(folders) and all(f.name.startswith("pkg-") for f in folders)
    assert sorted(cache.iterdir()) == sorted(folders[-KEEP:])  # the least recently used removed
    in_use = folders[-1]  # taken by a process still running: not removed, however many come after it
    for value in range(KEEP + 3, 2 * KEEP + 4):
        _edit_inner(package, value)
        folders.append(use_folder([package], "pkg", root=cache))
    # every folder taken in the last day kept (the one in use and the new ones), the older ones removed
    assert sorted(cache.iterdir()) == sorted([in_use, *folders[-(KEEP + 1):]])


def test_every_kernel_is_cached_in_its_layers_folder() -> None:
    """The engine's, a task's and the runtime's kernels each in the folder of their own layer,
    however the layers were imported."""
    from wbosc.behaviors.runtime import tick_checks
    from wbosc.controller import engine
    from wbosc.primitives import policies

    for module, layer in ((engine, "controller"), (policies, "primitives"), (tick_checks, "behaviors")):
        kernels = [value for value in vars(module).values() if hasattr(value, "stats") and hasattr(value, "py_func")]
        assert kernels, module.__name__
        for kernel in kernels:
            folder = Path(kernel._cache._cache_path)
            assert folder.is_relative_to(kernel_folder(module.__name__)) and folder.parent.name.startswith(
                f"{layer}-"), (kernel, folder)
    with pytest.raises(LookupError, match="not in a registered layer"):
        kernel_folder("somewhere.else")


def test_no_kernel_is_declared_with_numbas_own_njit() -> None:
    """A kernel declared with ``numba.njit(cache=True)`` would go back to numba's per-file cache,
    stale after an edit of a kernel it calls: every module uses ``kernel_cache.njit``."""
    repo = Path(__file__).resolve().parents[1]
    direct = re.compile(r"^from numba import[^\n]*\bnjit\b|\bnumba\.njit\(", re.MULTILINE)
    offenders = [str(path.relative_to(repo)) for layer in ("controller", "primitives", "behaviors", "gui")
                 for path in sorted((repo / layer).rglob("*.py"))
                 if path.name != "kernel_cache.py" and direct.search(path.read_text(encoding="utf-8"))]
    assert offenders == []
