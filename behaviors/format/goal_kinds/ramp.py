"""``{ramp: {from?, to, duration}}``: a smooth (minimum-jerk) move between two end points, then hold."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack
from wbosc.behaviors.format.goal_kinds.trajectory import Trajectory
from wbosc.behaviors.format.schema_refs import ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class RampGoal(Trajectory):
    """Smooth (minimum-jerk) interpolation from ``start`` to ``end`` over ``duration`` seconds, then hold
    (an orientation turns about one axis, the short way: the task's ``goal_ramp``).

    ``start`` None means the value at state entry (or, for a task kept from the previous state,
    the goal it was tracking, with its velocity and acceleration: no jerk at the switch)."""

    KEY = "ramp"
    NOUN = "a ramp"
    DESCRIPTION = ("{from?, to, duration}: smooth (minimum-jerk) interpolation; from defaults to the value at "
                   "state entry.")
    ARGUMENTS = {
        "from": "Start value (default: current value at state entry).",
        "to": "End value.",
        "duration": "Seconds.",
    }
    REQUIRED = ("to", "duration")

    start: GoalKind | None
    end: GoalKind
    duration: float
    span: Span

    @classmethod
    def argument_schemas(cls, endpoint: dict) -> dict[str, dict]:
        return {"from": endpoint, "to": endpoint, "duration": ref("number")}

    @classmethod
    def parse(cls, reader: GoalReader, node: YNode) -> RampGoal | None:
        body = reader.body(node, cls)
        if body is None:
            return None
        start = reader.endpoint(body.get("from")) if "from" in body else None
        end = reader.endpoint(body.get("to"))
        duration = reader.number(body.get("duration"), "ramp duration", 0.0)
        if end is None or duration is None or ("from" in body and start is None):
            return None
        return cls(start, end, duration, node.span)

    def track(self, source: GoalSource) -> GoalTrack:
        end = self.end.endpoint(source)()
        previous = source.previous
        if self.start is not None:
            ramp = source.ramp(self.start.endpoint(source)(), end, self.duration)
        elif previous is not None and previous[0].shape == end.shape:
            ramp = source.ramp(previous[0], end, self.duration, previous[1], previous[2])
        else:
            ramp = source.ramp(source.current(), end, self.duration)
        return GoalTrack(ramp.sample, moving=True, settles_at=self.duration)
