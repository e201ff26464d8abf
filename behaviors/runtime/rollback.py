"""Put objects back as they were: what a failed hot reload must leave of the running skill.

A reload changes the runner and the objects it keeps (tasks and their policies: gains, a fresh
command that unlocks joints; the transition log it appends to) before it has finished building the
new version. Should it raise half-way, the previous version must run on exactly as it was, so the
reload takes a :func:`snapshot` of those objects first and :func:`restore` puts back every
attribute, and the contents of every array, list, dict and set attribute, in place (some are
changed in place, and others may hold views of them or references to them).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

#: Attribute values whose contents are saved (a shallow copy) and restored in place.
_CONTAINERS = (np.ndarray, list, dict, set)


@dataclass(frozen=True)
class _Saved:
    obj: object
    attributes: dict
    contents: dict[str, object]  # copies of the container attributes' contents


def snapshot(objects: Iterable[object]) -> list[_Saved]:
    """The attributes of each object (those with a ``__dict__``; each object once), with copies of
    their containers' contents."""
    saved, seen = [], set()
    for obj in objects:
        if id(obj) in seen or not hasattr(obj, "__dict__"):
            continue
        seen.add(id(obj))
        attributes = dict(vars(obj))
        contents = {name: value.copy() for name, value in attributes.items() if isinstance(value, _CONTAINERS)}
        saved.append(_Saved(obj, attributes, contents))
    return saved


def restore(saved: list[_Saved]) -> None:
    """Every object's attributes as snapshotted: the same values bound, containers holding what
    they held."""
    for entry in saved:
        attributes = vars(entry.obj)
        attributes.clear()
        attributes.update(entry.attributes)
        for name, contents in entry.contents.items():
            _refill(attributes[name], contents)


def _refill(container: object, contents: object) -> None:
    """Put ``contents`` back into ``container`` in place (a read-only array is left alone)."""
    if isinstance(container, np.ndarray):
        if container.flags.writeable:
            container[...] = contents
    elif isinstance(container, list):
        container[:] = contents
    else:  # dict or set
        container.clear()
        container.update(contents)
