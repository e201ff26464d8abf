"""Transition conditions and goal kinds by key, found like task types (:mod:`wbosc.primitives.registry`).

Every module of ``behaviors/format/conditions`` and ``behaviors/format/goal_kinds`` is imported
once; each :class:`~wbosc.behaviors.format.condition.Condition` (resp.
:class:`~wbosc.behaviors.format.goal_kind.GoalKind`) subclass defined there with its own ``KEY``
is registered under it. The loader, the JSON Schema and the runner read conditions and goal kinds
from :data:`CONDITIONS` and :data:`GOAL_KINDS` only, so adding one is adding a module.
A package outside wbosc adds its own with :meth:`Kinds.add_package` (and takes them back with
:meth:`Kinds.remove`).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Iterator, Mapping
from types import ModuleType
from typing import Generic, TypeVar

from wbosc.behaviors.format import conditions, goal_kinds
from wbosc.behaviors.format.condition import Condition
from wbosc.behaviors.format.goal_kind import GoalKind
from wbosc.primitives.discovery import discover

T = TypeVar("T")


class Kinds(Mapping[str, type[T]], Generic[T]):
    """``{KEY: class}`` of the subclasses of ``base`` found in packages, in the order found."""

    def __init__(self, base: type[T], what: str, package: ModuleType) -> None:
        self.base, self.what = base, what
        self._classes: dict[str, type[T]] = {}
        self.add_package(package)

    def add_package(self, package: ModuleType | str) -> tuple[str, ...]:
        """Register the classes defined in the modules of ``package`` (a package or its import
        name); returns their keys. A key that is already registered is refused (TypeError)."""
        module = importlib.import_module(package) if isinstance(package, str) else package
        found = discover(module, self.base, "KEY", self.what)
        taken = sorted(set(found) & set(self._classes))
        if taken:
            raise TypeError(f"{self.what} '{taken[0]}' of {found[taken[0]].__module__} is already defined by "
                            f"{self._classes[taken[0]].__module__}")
        self._classes.update(found)
        return tuple(found)

    def remove(self, keys: Iterable[str]) -> None:
        """Unregister ``keys`` (e.g. those :meth:`add_package` returned)."""
        for key in keys:
            del self._classes[key]

    def __getitem__(self, key: str) -> type[T]:
        return self._classes[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._classes)

    def __len__(self) -> int:
        return len(self._classes)


CONDITIONS: Kinds[Condition] = Kinds(Condition, "condition", conditions)  # type: ignore[type-abstract]  # the base to filter by
GOAL_KINDS: Kinds[GoalKind] = Kinds(GoalKind, "goal kind", goal_kinds)  # type: ignore[type-abstract]  # the base to filter by


def keyed_goal_kinds() -> dict[str, type[GoalKind]]:
    """The goal kinds written under their key (all but the constant)."""
    return {key: kind for key, kind in GOAL_KINDS.items() if not kind.PLAIN}


def trajectory_goal_kinds() -> tuple[str, ...]:
    """Keys of the trajectory kinds (ramp, sinusoid, ...)."""
    return tuple(key for key, kind in GOAL_KINDS.items() if kind.TRAJECTORY)


def plain_goal_kind() -> type[GoalKind]:
    """The kind written as the value itself: the constant."""
    return next(kind for kind in GOAL_KINDS.values() if kind.PLAIN)
