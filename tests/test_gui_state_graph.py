"""The GUI's state-machine graph (inline SVG) for every shipped skill: well-formed, one node per
state, one edge per connected pair, no overlapping states, the active state marked."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from itertools import combinations
from pathlib import Path

import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.conditions import describe
from wbosc.gui.state_graph import StateGraph

REPO = Path(__file__).resolve().parents[1]
SVG = "{http://www.w3.org/2000/svg}"


def _info(path: Path) -> dict:
    """What the engine's skill queryable answers (behaviors.live.service.LiveService.skill_info)."""
    skill = load_skill(path)
    return {"states": skill.runnable_states(), "initial_state": skill.initial_state, "terminal": list(skill.terminal),
            "transitions": [[s, t, describe(tr.when) if tr is not None else "timeout", bool(tr and tr.confirm)]
                            for s, t, tr in skill.graph()]}


@pytest.mark.parametrize("path", sorted((REPO / "yaml_skills").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_skill_draws_as_a_graph(path: Path) -> None:
    info = _info(path)
    graph = StateGraph(info)
    active = info["states"][-1]
    root = ET.fromstring(graph.svg(active))
    nodes = root.findall(f"{SVG}g[@class='state']") + root.findall(f"{SVG}g[@class='state active']")
    assert sorted(n.get("data-state") for n in nodes) == sorted(info["states"])
    assert [n.get("data-state") for n in root.findall(f"{SVG}g[@class='state active']")] == [active]
    pairs = {(s, t) for s, t, _, _ in info["transitions"]}
    assert len(root.findall(f"{SVG}g[@class='transition']")) == len(pairs)
    for a, b in combinations(graph.boxes.values(), 2):  # no two states drawn on top of each other
        apart_x = abs(a.xy[0] - b.xy[0]) >= (a.w + b.w) / 2
        apart_y = abs(a.xy[1] - b.xy[1]) >= (a.h + b.h) / 2
        assert apart_x or apart_y


def test_the_pending_transition_is_drawn_in_its_own_colour() -> None:
    info = _info(REPO / "yaml_skills" / "reach.yaml")
    graph = StateGraph(info)
    assert "url(#arrow-pending)" not in graph.svg("reach")
    svg = graph.svg("reach", pending="hold")
    assert svg.count("url(#arrow-pending)") == 1 and "<title>reach → hold:" in svg
