"""``contact_force``: the force measured at a contact above and/or below thresholds, optionally for a time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader


@dataclass(frozen=True)
class ContactForce(Condition):
    """Force at contact ``contact`` above ``above`` and/or below ``below`` newtons, for at least
    ``duration`` seconds (the YAML key is ``for``; 0: now)."""

    KEY = "contact_force"
    SCHEMA = {
        "type": "object",
        "properties": {
            "contact": described(ref("contact"), "Contact name."),
            "above": described(ref("number"), "Newtons."),
            "below": described(ref("number"), "Newtons."),
            "for": described(ref("number"), "Seconds the threshold must hold (default 0)."),
        },
        "required": ["contact"],
        "anyOf": [{"required": ["above"]}, {"required": ["below"]}],
        "additionalProperties": False,
        "description": "{contact, above | below, for?}: contact force threshold (N), held for a time.",
    }

    contact: str
    above: float | None
    below: float | None
    span: Span
    duration: float = 0.0

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> ContactForce | None:
        args = reader.arguments(value, cls)
        if args is None:
            return None
        contact = reader.contact(args.get("contact"), "contact_force")
        if "above" not in args and "below" not in args:
            reader.error(args, "contact_force: give `above: N` and/or `below: N`")
            return None
        above = reader.number(args.get("above"), "contact_force above") if "above" in args else None
        below = reader.number(args.get("below"), "contact_force below") if "below" in args else None
        duration = reader.number(args.get("for"), "contact_force for", 0.0) if "for" in args else 0.0
        if contact is None or ("above" in args and above is None) or ("below" in args and below is None) \
                or duration is None:
            return None
        return cls(contact, above, below, span, duration)

    def _within(self, context: ConditionContext) -> bool:
        force = context.contact_forces.get(self.contact, 0.0)
        if self.above is not None and not force > self.above:
            return False
        return self.below is None or force < self.below

    def track(self, context: ConditionContext) -> None:
        context.note(self, self._within(context))

    def holds(self, context: ConditionContext) -> bool:
        if self.duration <= 0:
            return self._within(context)
        held = context.held_for(self)
        return held is not None and held >= self.duration

    def describe(self, nested: bool = False) -> str:
        bounds = [f"> {self.above:g} N" if self.above is not None else "",
                  f"< {self.below:g} N" if self.below is not None else ""]
        held = f" for {self.duration:g} s" if self.duration > 0 else ""
        return f"{self.contact} force {' and '.join(b for b in bounds if b)}{held}"
