"""``{sinusoid: {center?, amplitude, frequency, phase?, fade_in?}}``: an oscillation about a centre."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack
from wbosc.behaviors.format.goal_kinds.trajectory import Trajectory
from wbosc.behaviors.format.loading.nodes import is_number
from wbosc.behaviors.format.schema_refs import ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode
from wbosc.primitives.trajectories import FadeIn, Sample, Sinusoid

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class SinusoidGoal(Trajectory):
    """``center + amplitude * sin(2 pi frequency t + phase)``, t = time in state.

    ``center`` None means the value at state entry. ``amplitude`` has the goal's shape (or is a
    scalar applied to every component). ``fade_in`` > 0: the oscillation's amplitude rises
    smoothly from 0 over that many seconds (starts at rest)."""

    KEY = "sinusoid"
    NOUN = "a sinusoid"
    DESCRIPTION = "{center?, amplitude, frequency, phase?}: center defaults to the value at state entry."
    ARGUMENTS = {
        "center": "Centre value (default: current value at state entry).",
        "amplitude": "Amplitude (same shape as the goal, or a scalar).",
        "frequency": "Hz.",
        "phase": "Radians (default 0).",
        "fade_in": "Seconds over which the amplitude rises from 0 (default 0: starts at full amplitude).",
    }
    REQUIRED = ("amplitude", "frequency")

    center: GoalKind | None
    amplitude: object
    frequency: float
    phase: float
    fade_in: float
    span: Span

    @classmethod
    def argument_schemas(cls, endpoint: dict) -> dict[str, dict]:
        return {
            "center": endpoint,
            "amplitude": {"anyOf": [ref("number"), ref("vector"), {"type": "object"}]},
            "frequency": ref("number"),
            "phase": ref("number"),
            "fade_in": ref("number"),
        }

    @classmethod
    def parse(cls, reader: GoalReader, node: YNode) -> SinusoidGoal | None:
        body = reader.body(node, cls)
        if body is None:
            return None
        center = reader.endpoint(body.get("center")) if "center" in body else None
        amplitude_node = body.items["amplitude"][1]
        resolved, amplitude = reader.resolve(amplitude_node)
        if resolved and not (is_number(amplitude) or (
                isinstance(amplitude, list) and amplitude and all(is_number(v) for v in amplitude)) or (
                isinstance(amplitude, dict) and all(is_number(v) for v in amplitude.values()))):
            reader.error(amplitude_node, "sinusoid amplitude: expected a number or a list of numbers")
            resolved = False
        frequency = reader.number(body.get("frequency"), "sinusoid frequency", 0.0)
        phase = reader.number(body.get("phase"), "sinusoid phase") if "phase" in body else 0.0
        fade_in = reader.number(body.get("fade_in"), "sinusoid fade_in", 0.0) if "fade_in" in body else 0.0
        if not resolved or frequency is None or phase is None or fade_in is None or (
                "center" in body and center is None):
            return None
        size = reader.goal_size()
        if isinstance(amplitude, list) and size is not None and len(amplitude) not in (1, size):
            reader.error(amplitude_node, f"sinusoid amplitude: {len(amplitude)} numbers for a goal of {size}",
                         f"give {size} numbers, one per goal coordinate, or one number for all")
            return None
        if isinstance(amplitude, list):
            amplitude = tuple(float(v) for v in amplitude)
        return cls(center, amplitude, frequency, phase, fade_in, node.span)

    def track(self, source: GoalSource) -> GoalTrack:
        center = source.current() if self.center is None else self.center.endpoint(source)()
        amplitude = np.broadcast_to(np.asarray(self.amplitude, dtype=float), center.shape).copy()
        wave = Sinusoid(np.zeros_like(center), amplitude, self.frequency, self.phase)
        oscillation = FadeIn(wave, 0.0, self.fade_in) if self.fade_in > 0 else wave

        def sample(t: float) -> Sample:
            p, v, a = oscillation.sample(t)
            return center + p, v, a

        return GoalTrack(sample, moving=True, settles_at=float("inf"))
