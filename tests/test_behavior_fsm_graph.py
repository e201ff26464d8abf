"""Mermaid export of the shipped skills' state machines."""

from __future__ import annotations

from pathlib import Path

import pytest

from wbosc.behaviors.fsm_graph import mermaid
from wbosc.behaviors.loader import load_skill

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", sorted((REPO / "yaml_skills").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_state_and_transition_is_drawn(path: Path) -> None:
    skill = load_skill(path)
    text = mermaid(skill)
    lines = text.splitlines()
    assert lines[0] == "stateDiagram-v2"
    assert f"    [*] --> s_{skill.initial_state}" in lines
    for name, state in skill.states.items():
        declared = any(line.startswith("    state ") and line.endswith(f" as s_{name}") for line in lines)
        assert declared != state.abstract, name
    edges = [line for line in lines if " --> " in line and "[*]" not in line]
    assert len(edges) == len(skill.graph())
    for name in skill.terminal:
        assert f"    s_{name} --> [*]" in lines
        assert any(line.startswith(f'    state "{name} ✓"') for line in lines)


def test_labels_name_conditions_and_confirmations() -> None:
    text = mermaid(load_skill(REPO / "yaml_skills" / "reach.yaml"))
    assert "s_reach --> s_hold : right_hand converged" in text
    assert "s_reach --> s_retract : right_hand infeasible (κ > 1000 for 0.5 s)" in text
    assert "s_hold --> s_retract : after 2 s or event 'release' ⏸" in text
    assert "s_look --> s_lift : timeout 5 s" in text
    assert "stand" not in text.replace("stand_", "")  # the abstract base is not drawn
