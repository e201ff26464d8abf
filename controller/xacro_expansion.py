"""xacro files (``urdf: robot.urdf.xacro``) expanded into the URDF the robot is built from.

Expanded with the ``xacro`` package (ROS's own macro processor, on PyPI without ROS), with the
description's ``args`` as ``<xacro:arg>`` values. The expansion is written to the cache folder
(:func:`wbosc.controller.mesh_cache.cache_dir`, ``xacro/``), named after its content, so that a
message about the URDF (``file:line:col``) names a file the user can open. Includes are read
relative to the including file. ``$(find PKG)`` needs ROS's package index (ament), which is not
here: such a file is refused with that said.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Mapping
from pathlib import Path

from wbosc.controller.description_yaml import RobotDescriptionError
from wbosc.controller.mesh_cache import cache_dir

#: xacro keeps its state (arguments, file stack) in module globals: one expansion at a time.
_XACRO_LOCK = threading.Lock()


def is_xacro(path: Path) -> bool:
    """Whether ``path`` names a xacro file (``.xacro``, e.g. ``robot.urdf.xacro``)."""
    return path.suffix.lower() == ".xacro"


def expand_xacro(path: Path, args: Mapping[str, str]) -> tuple[str, Path]:
    """The URDF text of the xacro file ``path`` with ``args``, and the cached file holding it."""
    import xacro  # noqa: PLC0415 (only xacro robots need it)

    with _XACRO_LOCK:
        try:
            document = xacro.process_file(str(path), mappings=dict(args))
        except Exception as exc:  # xacro's own errors, XML errors of the file or of an include
            hint = ("; $(find PKG) needs ROS's package index, which is not installed: write the path relative to "
                    "the including file instead") if "ament_index_python" in str(exc) else ""
            message = " ".join(str(exc).split())
            raise RobotDescriptionError(f"{path}: xacro cannot expand it: {message}{hint}") from exc
    text = document.toprettyxml(indent="  ")
    digest = hashlib.sha1(f"{path.resolve()}\n{text}".encode()).hexdigest()[:16]
    target = cache_dir() / "xacro" / f"{path.name.removesuffix('.xacro')}-{digest}.urdf"
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(text, encoding="utf-8")
        os.replace(partial, target)  # atomic: concurrent runs never read half a file
    return text, target
