"""A skill's state machine as a Mermaid ``stateDiagram-v2`` (for the GUI and documentation).

``mermaid(skill)`` lists the runnable states (abstract bases are left out), an edge from
``[*]`` to the initial state, one edge per transition labelled with its condition (``describe``
of the runner's log; ``confirm`` transitions are marked ``⏸``), a dashed-style ``timeout`` edge
for ``on_timeout``, and an edge to ``[*]`` from each terminal state.
"""

from __future__ import annotations

import re

from wbosc.behaviors.conditions import describe
from wbosc.behaviors.skill import Skill

_SAFE = re.compile(r"[^A-Za-z0-9_]")


def _node(name: str) -> str:
    """A Mermaid-safe state id (names are YAML keys: may contain '-', '.', spaces)."""
    return "s_" + _SAFE.sub("_", name)


def _label(text: str) -> str:
    # ':' starts a label and ';', '#', newlines end statements in Mermaid: keep labels inert
    return text.replace("#", "").replace(";", ",").replace(":", " ").replace("\n", " ").strip()


def mermaid(skill: Skill) -> str:
    lines = ["stateDiagram-v2"]
    runnable = skill.runnable_states()
    for name in runnable:
        state = skill.states[name]
        title = name + (" ✓" if name in skill.terminal else "")
        lines.append(f'    state "{_label(title)}" as {_node(name)}')
        if state.description:
            lines.append(f"    note right of {_node(name)} : {_label(state.description)}")
    lines.append(f"    [*] --> {_node(skill.initial_state)}")
    for name in runnable:
        state = skill.states[name]
        for transition in state.transitions:
            label = describe(transition.when) + (" ⏸" if transition.confirm else "")
            lines.append(f"    {_node(name)} --> {_node(transition.to)} : {_label(label)}")
        if state.on_timeout:
            lines.append(f"    {_node(name)} --> {_node(state.on_timeout)} : timeout {state.timeout:g} s")
    for name in skill.terminal:
        lines.append(f"    {_node(name)} --> [*]")
    return "\n".join(lines) + "\n"
