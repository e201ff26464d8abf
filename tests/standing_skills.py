"""Skill texts the tests share: the G1 standing on both feet (CoM, pelvis upright, home posture)."""

from __future__ import annotations

#: One state's keys: both feet in contact, balance, pelvis upright, residual home posture.
STANCE = """\
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
"""


def standing_skill(name: str, after: float | None = 0.5, header: str = "") -> str:
    """A G1 skill named ``name``: ``stand``, then after ``after`` seconds the terminal ``done``
    (``after`` None: ``stand`` alone, forever). ``header``: top-level keys added (scene, parameters)."""
    text = f"name: {name}\nrobot: g1\n{header}states:\n  stand:\n{STANCE}"
    if after is None:
        return text + "initial_state: stand\n"
    return (text + f"    transitions:\n      - {{to: done, when: {{after: {after}}}}}\n  done:\n{STANCE}"
            "initial_state: stand\nterminal: [done]\n")
