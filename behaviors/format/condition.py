"""What a transition condition is, and what it reads while a skill runs.

A condition is a frozen dataclass defined in one module of ``behaviors/format/conditions`` (found
by :mod:`wbosc.behaviors.format.registry`). The class says everything about it: how it is
written (``KEY``, its JSON Schema fragment ``SCHEMA``), read from YAML (``parse``, with problems at
``file:line:col``), evaluated against the running skill (``holds``) and named in the transition
log (``describe``); a condition held ``for:`` a time tracks since when (``track``). Conditions are
structured data, never code. The loader, the JSON Schema, the runner and the GUI reach conditions
through this interface only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Hashable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader
    from wbosc.primitives.action_primitive import ActionPrimitive


@dataclass
class ConditionContext:
    """What conditions read; the runner fills it every tick: the state's clock, its primitive and the
    latest measurements. ``held_since``: per key a condition chooses, the time in state since which
    its test has held (conditions with ``for:``, see :meth:`note`)."""

    time_in_state: float
    primitive: ActionPrimitive
    condition_numbers: dict[str, float]
    contact_forces: dict[str, float]  # measured contact force magnitude per contact (N)
    events: set[str]
    fallen: bool
    goals_settle_at: dict[str, float] = field(default_factory=dict)  # per task, time in state
    blocked: dict[str, tuple[str, ...]] = field(default_factory=dict)  # blocked task -> its joints
    held_since: dict[Hashable, float] = field(default_factory=dict)

    def note(self, key: Hashable, holding: bool) -> None:
        """Record whether the test behind ``key`` holds now (the time it started holding is kept)."""
        if holding:
            self.held_since.setdefault(key, self.time_in_state)
        else:
            self.held_since.pop(key, None)

    def held_for(self, key: Hashable) -> float | None:
        """Seconds the test behind ``key`` has held without a break; None when it does not hold."""
        since = self.held_since.get(key)
        return None if since is None else self.time_in_state - since

    def held_at_least(self, key: Hashable, duration: float) -> bool:
        """Whether the test behind ``key`` has held for ``duration`` seconds without a break."""
        held = self.held_for(key)
        return held is not None and held >= duration


class Condition(ABC):
    """A transition condition: subclasses are frozen dataclasses with a ``span`` field (where the
    condition is written) and these class attributes:

    * ``KEY``: the YAML key (``{KEY: value}``, exactly one key per condition);
    * ``SCHEMA``: JSON Schema of ``value``, with a ``description`` (it may refer to the shared
      definitions of :mod:`~wbosc.behaviors.format.schema_refs`; ``#/definitions/condition`` is a
      nested condition). For a mapping ``value``, its ``properties`` and ``required`` are also the
      keys :meth:`ConditionReader.arguments` accepts and requires.
    """

    KEY: ClassVar[str]
    SCHEMA: ClassVar[dict]
    span: Span

    @classmethod
    @abstractmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Condition | None:
        """The condition written ``{KEY: value}`` at ``span``; None once ``reader`` reported why not."""

    @abstractmethod
    def holds(self, context: ConditionContext) -> bool:
        """True when the condition is satisfied now."""

    @abstractmethod
    def describe(self, nested: bool = False) -> str:
        """Short human-readable cause for the transition log; ``nested``: inside another
        combination (a combination of several conditions is then bracketed)."""

    def track(self, context: ConditionContext) -> None:  # noqa: B027 (a hook: a no-op by default)
        """Called every tick before :meth:`holds`, for conditions that must hold for a time
        (``context.note`` / ``context.held_for``); nothing by default."""

    def children(self) -> tuple[Condition, ...]:
        """The conditions nested in this one (``all``, ``any``, ``not``); none by default."""
        return ()


def walk_conditions(condition: Condition) -> Iterator[Condition]:
    """``condition`` and every condition nested in it, depth first."""
    yield condition
    for sub in condition.children():
        yield from walk_conditions(sub)
