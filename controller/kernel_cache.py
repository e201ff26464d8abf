"""Where the compiled kernels are cached: a folder named after the sources they are built from.

numba's on-disk cache (``@njit(cache=True)``) checks only the file of the function it compiled:
a kernel that calls a kernel of another module keeps running its cached machine code after that
other module is edited (``engine_tick`` still ran the old ``level_torques_into`` after an edit of
``prioritized_control.py`` alone, measured). So each layer points numba at a folder named after a
digest of every module defining kernels in it and in the layers below it (kernels only call
downwards), set in its ``__init__`` before any of its kernels is defined: an edit of any kernel
module sends the kernels of its layer and those above to a fresh folder, where they are compiled
again as they are first called, and never runs stale code. The price: such an edit recompiles
every kernel a run calls (a minute and a half for all of them, ``kernel_warm_up``), not only
those of the edited file. Editing a module without kernels recompiles nothing.

The folders live under ``$NUMBA_CACHE_DIR`` when it is set, else under ``<cache>/kernels``
(``mesh_cache.cache_dir``: ``$WBOSC_CACHE``, else ``$XDG_CACHE_HOME/wbosc`` or
``~/.cache/wbosc``), one per layer and version of its sources (``controller-<digest>``, ...); of
each layer's, the ``KEEP`` most recently used are kept.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
from pathlib import Path

import numba

from wbosc.controller.mesh_cache import cache_dir

#: Kernel folders kept (the others, least recently used first, are removed).
KEEP = 4
#: What marks a module as defining kernels: a line starting with the decorator.
KERNEL_MARK = re.compile(rb"^[ \t]*@njit", re.MULTILINE)


def kernel_digest(packages: list[Path]) -> str:
    """A digest of the paths (relative to their package's parent) and contents of the modules of
    ``packages`` (folders, searched recursively) that define kernels."""
    digest = hashlib.sha256(numba.__version__.encode())
    for package in packages:
        digest.update(_package_digest(package))
    return digest.hexdigest()[:20]


def _package_digest(package: Path) -> bytes:
    """One package's part of ``kernel_digest``; its files are read again only when their stamps
    change (every layer above reads the layers below it)."""
    paths = sorted(package.rglob("*.py"))
    stamps = tuple((path, path.stat().st_mtime_ns, path.stat().st_size) for path in paths)
    known = _PACKAGE_DIGESTS.get(package)
    if known is not None and known[0] == stamps:
        return known[1]
    digest = hashlib.sha256()
    for path in paths:
        text = path.read_bytes()
        if KERNEL_MARK.search(text):
            digest.update(path.relative_to(package.parent).as_posix().encode() + b"\0" + text + b"\0")
    _PACKAGE_DIGESTS[package] = (stamps, digest.digest())
    return digest.digest()


#: package -> (its files' stamps, its part of the digest) as last read.
_PACKAGE_DIGESTS: dict[Path, tuple[tuple, bytes]] = {}


def use_kernel_cache(packages: list[Path], root: Path | None = None) -> Path:
    """Point numba's cache at the folder of ``packages``' kernel sources under ``root`` (default
    ``$NUMBA_CACHE_DIR`` if set, else ``<cache>/kernels``) for the kernels defined from now on,
    and remove all but the ``KEEP`` most recently used folders of the layer (the last package).
    Returns the folder."""
    configured = os.environ.get("NUMBA_CACHE_DIR")
    base = root if root is not None else Path(configured) if configured else cache_dir() / "kernels"
    layer = packages[-1].name
    folder = base / f"{layer}-{kernel_digest(packages)}"
    folder.mkdir(parents=True, exist_ok=True)
    folder.touch()  # most recently used
    numba.config.CACHE_DIR = str(folder)
    _prune(base, layer)
    return folder


def _prune(base: Path, layer: str) -> None:
    """Keep the ``KEEP`` most recently used folders of ``layer``."""
    folders = sorted((path for path in base.glob(f"{layer}-*") if path.is_dir()), key=lambda path: path.stat().st_mtime,
                     reverse=True)
    for stale in folders[KEEP:]:
        shutil.rmtree(stale, ignore_errors=True)  # another process may be removing it too
