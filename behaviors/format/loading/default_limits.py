"""``joint_limits:``: the robot's joint limits held by every state at its top priority, when the skill asks for it.

``joint_limits: true`` (or a mapping) gives every runnable state the seed's locking attractor
(Fig. 8) as its first level, a task named ``joint_limits``, unless the state has a
``joint_limits`` task of its own (that one is used: narrowed joints, other margins). The mapping
takes the keys of a ``joint_limits`` task, checked like one (``margins`` maps joint names or
wildcards to their own margins). Its locks blend in and out without a torque step
(``JointLimitsTask``), so a state whose joints never come near a stop runs exactly as without it.

**Not on by default** (measured, 2026-12-24): with it on, 17 of the 18 shipped skills meet their
expectations (one_foot completes, its lifted foot slipping 12 ticks against a bound of 8), but a
new user's low reach to the side (tests/test_blocked_tasks.py), which stalls at the
G1's waist-roll stop and is reported blocked without it, falls with it (the waist roll reaches
its lock at 2.4 rad/s; stopping it there, with the seed's instant lock as with the ramped one,
tips the feet), and a gaze at the raised hand falls with and without it.

The default leaves out the joints that carry the state's contacts (a standing leg: the chain
from the foot to the pelvis). Locking one of those takes a degree of freedom from balance while
the contact already holds the leg: measured on ``one_foot.yaml``, whose stance ankle roll comes
within 0.05 rad (and 0.02) of its stop, a lock there toppled the robot (the leg never touches the
stop without it). Their stops are still reported (``joint_limit_hits``, blocked tasks); a skill
that wants them guarded lists them (``joints:``).
"""

from __future__ import annotations

from dataclasses import replace

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.nodes import mapping
from wbosc.behaviors.format.loading.tasks import task
from wbosc.behaviors.format.loading.templates import Draft
from wbosc.behaviors.format.skill import StateSpec, TaskSpec
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode, YScalar
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask

#: The skill-wide task's name (conditions, plots and telemetry see it as any other task).
NAME = "joint_limits"
TYPE = JointLimitsTask.TYPE
#: Margin (rad) of the skill-wide locks: a joint is held this far from its stops. Smaller than a
#: task's own default (0.1): measured in an earlier session, 8 of 17 shipped skills bring a joint
#: within 0.1 rad of a stop (stand.yaml's ankle rolls come within 0.084 rad of theirs).
MARGIN = 0.05


def default_limits(ctx: Context, node: YNode | None, top: Span, model_rate: float | None) -> TaskSpec | None:
    """The joint-limit task of ``joint_limits:`` (``true``: the defaults), or None when the entry is
    absent, ``false`` or has errors (reported)."""
    if node is None or (isinstance(node, YScalar) and node.value is False):
        return None
    if isinstance(node, YScalar) and node.value is True:
        node, span = None, top
    else:
        span = node.span
    items: dict = {}
    if node is not None:
        body = mapping(ctx, node, "joint_limits")
        if body is None:
            return None
        for key in ("name", "type"):
            if key in body:
                ctx.err(body.items[key][0], f"joint_limits: '{key}' is implied (the default limits are the task "
                                            f"'{NAME}' of type '{TYPE}')", "remove it")
        items = {k: v for k, v in body.items.items() if k not in ("name", "type")}
    items["name"] = (YScalar(span, "name"), YScalar(span, NAME))
    items["type"] = (YScalar(span, "type"), YScalar(span, TYPE))
    period = 1.0 / (model_rate or fmt.SERVO_RATE_HZ)  # the ramps advance once per model update
    for key, value in (("margin", MARGIN), ("period", period)):
        if key not in items:
            items[key] = (YScalar(span, key), YScalar(span, value))
    return task(ctx, Draft(items, span), 0, "joint_limits")


def with_default_limits(ctx: Context, state: StateSpec, limits: TaskSpec | None) -> StateSpec:
    """``state`` with ``limits`` as its first level, unless it has a joint-limit task of its own
    (or is abstract: what inherits it gets the default itself). Without ``joints:`` the default
    guards every joint but those carrying the state's contacts (``joints_carrying``)."""
    if limits is None or state.abstract or any(spec.type == TYPE for spec in state.tasks):
        return state
    if "joints" not in limits.config and ctx.robot is not None:
        robot = ctx.robot.model
        carrying = {joint for contact in state.contacts for joint in robot.joints_carrying(f"contact:{contact}")}
        guarded = [joint for joint in robot.joint_names if joint not in carrying]
        if not guarded:
            return state
        limits = replace(limits, config={**limits.config, "joints": guarded})
    clash = next((spec for spec in state.tasks if spec.name == NAME), None)
    if clash is not None:
        ctx.err(clash.span, f"state '{state.name}': a task called '{NAME}' is not a joint-limit task; the name is "
                            "the joint limits' (`joint_limits:` at the top)", "rename it")
        return state
    levels = ((limits,), *(tuple(replace(spec, priority=spec.priority + 1) for spec in level)
                           for level in state.levels))
    posture = None if state.posture is None else replace(state.posture, priority=state.posture.priority + 1)
    return replace(state, levels=levels, posture=posture)
