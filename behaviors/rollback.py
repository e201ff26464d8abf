"""Put objects back as they were: what a failed hot reload must leave of the running skill.

A reload changes the tasks it keeps in place (their gains, a fresh command that unlocks joints)
before it has finished building the new version. Should it raise half-way, the previous version
must run on exactly as it was, so the reload takes a :func:`snapshot` of those objects first and
:func:`restore` puts back every attribute, and the contents of every array attribute (some are
changed in place, and others may hold views of them).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class _Saved:
    obj: object
    attributes: dict
    arrays: dict[str, np.ndarray]  # copies of the array attributes' contents


def snapshot(objects: Iterable[object]) -> list[_Saved]:
    """The attributes of each object (those with a ``__dict__``; each object once), with copies of
    their array contents."""
    saved, seen = [], set()
    for obj in objects:
        if id(obj) in seen or not hasattr(obj, "__dict__"):
            continue
        seen.add(id(obj))
        attributes = dict(vars(obj))
        arrays = {name: value.copy() for name, value in attributes.items() if isinstance(value, np.ndarray)}
        saved.append(_Saved(obj, attributes, arrays))
    return saved


def restore(saved: list[_Saved]) -> None:
    """Every object's attributes as snapshotted: the same values bound, arrays holding what they held."""
    for entry in saved:
        attributes = vars(entry.obj)
        attributes.clear()
        attributes.update(entry.attributes)
        for name, contents in entry.arrays.items():
            array = attributes[name]
            if array.flags.writeable:
                array[...] = contents
