"""Where the compiled kernels are cached: a folder named after the sources they are built from.

numba's on-disk cache (``njit(cache=True)``) checks only the file of the function it compiled: a
kernel that calls a kernel of another module keeps running its cached machine code after that
other module is edited (``engine_tick`` still ran the old ``level_torques_into`` after an edit of
``prioritized_control.py`` alone, measured). So every kernel of wbosc is declared with this
module's ``njit``, which caches it in its layer's folder, named after a digest of every module
defining kernels in that layer and in the layers it calls (registered by each layer's
``__init__``, ``register_layer``; kernels only call downwards). An edit of any kernel module sends
the kernels of its layer and those above to a fresh folder, where they are compiled again as they
are first called, and stale code never runs. The price: such an edit recompiles every kernel a run
calls (a minute and a half for all of them, ``kernel_warm_up``), not only those of the edited
file. Editing a module without kernels recompiles nothing.

The folders live under ``$NUMBA_CACHE_DIR`` when it is set, else under ``<cache>/kernels``
(``mesh_cache.cache_dir``: ``$WBOSC_CACHE``, else ``$XDG_CACHE_HOME/wbosc`` or
``~/.cache/wbosc``), one per layer and version of its sources (``controller-<digest>``, ...); of
each layer's, the ``KEEP`` most recently used are kept, and any taken in the last day. Registering
a layer reads nothing and loads no numba (``wbosc --help`` stays fast); the digest is taken when
its first kernel is declared.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import time
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Any

from wbosc.controller.mesh_cache import cache_dir

#: Kernel folders kept per layer (the others, least recently used first, are removed) ...
KEEP = 4
#: ... unless one was taken less than this long ago (s): a process that took it may still run, and
#: would fail to save a kernel it compiles later (a reload adding a task type) into a removed folder.
IN_USE_S = 24 * 3600.0
#: What marks a module as defining kernels: a line starting with the decorator.
KERNEL_MARK = re.compile(rb"^[ \t]*@njit", re.MULTILINE)

#: layer (package name) -> the package folders its kernels' machine code depends on.
_LAYERS: dict[str, list[Path]] = {}
#: layer -> its cache folder, once taken.
_FOLDERS: dict[str, Path] = {}
#: package folder -> ((its modules, their stamps), its part of the digest), as last read.
_PACKAGE_DIGESTS: dict[Path, tuple[tuple, bytes]] = {}


def register_layer(layer: str, packages: list[Path]) -> None:
    """Declare that the kernels of package ``layer`` (and its modules) are built from the kernel
    modules of ``packages`` (its own folder and those of the layers it calls)."""
    _LAYERS[layer] = packages


def njit(**options: Any) -> Callable[[Callable], Callable]:
    """``numba.njit(**options)``; with ``cache=True`` the kernel is cached in its layer's folder
    (``kernel_folder``)."""
    import numba  # noqa: PLC0415 (a layer's __init__ imports this module: it must not load numba)

    def declare(function: Callable) -> Callable:
        if not options.get("cache"):
            return numba.njit(**options)(function)
        before = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(kernel_folder(function.__module__))
        try:
            return numba.njit(**options)(function)  # the cache's folder is fixed here, at declaration
        finally:
            numba.config.CACHE_DIR = before

    return declare


def kernel_folder(module: str) -> Path:
    """The cache folder of the kernels of ``module`` (a module of a registered layer)."""
    layer = max((name for name in _LAYERS if module == name or module.startswith(name + ".")), key=len,
                default=None)
    if layer is None:
        raise LookupError(f"{module}: not in a registered layer (wbosc.controller.kernel_cache.register_layer)")
    if layer not in _FOLDERS:
        _FOLDERS[layer] = use_folder(_LAYERS[layer], layer.rpartition(".")[2])
    return _FOLDERS[layer]


def kernel_digest(packages: list[Path]) -> str:
    """A digest of numba's version and of the paths (relative to their package's parent) and
    contents of the modules of ``packages`` (folders, searched recursively) that define kernels."""
    digest = hashlib.sha256(version("numba").encode())
    for package in packages:
        digest.update(_package_digest(package))
    return digest.hexdigest()[:20]


def _package_digest(package: Path) -> bytes:
    """One package's part of ``kernel_digest``, read once per process unless its files' stamps
    change: each layer above reads the layers below it again."""
    paths = sorted(package.rglob("*.py"))
    stamps = tuple((path.stat().st_mtime_ns, path.stat().st_size) for path in paths)
    known = _PACKAGE_DIGESTS.get(package)
    if known is not None and known[0] == (paths, stamps):
        return known[1]
    digest = hashlib.sha256()
    for path in paths:
        text = path.read_bytes()
        if KERNEL_MARK.search(text):
            digest.update(path.relative_to(package.parent).as_posix().encode() + b"\0" + text + b"\0")
    _PACKAGE_DIGESTS[package] = ((paths, stamps), digest.digest())
    return digest.digest()


def use_folder(packages: list[Path], name: str, root: Path | None = None) -> Path:
    """The folder ``<name>-<digest of packages' kernel sources>`` under ``root`` (default
    ``$NUMBA_CACHE_DIR`` if set, else ``<cache>/kernels``), created and marked most recently used;
    all but the ``KEEP`` most recently used folders of ``name`` are removed, those taken in the
    last ``IN_USE_S`` excepted."""
    configured = os.environ.get("NUMBA_CACHE_DIR")
    base = root if root is not None else Path(configured) if configured else cache_dir() / "kernels"
    folder = base / f"{name}-{kernel_digest(packages)}"
    folder.mkdir(parents=True, exist_ok=True)
    folder.touch()
    used = sorted((path for path in base.glob(f"{name}-*") if path.is_dir()), key=lambda path: path.stat().st_mtime,
                  reverse=True)
    now = time.time()
    for stale in used[KEEP:]:
        if now - stale.stat().st_mtime > IN_USE_S:
            shutil.rmtree(stale, ignore_errors=True)  # another process may be removing it too
    return folder
