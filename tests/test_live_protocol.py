"""Protocol validation, gain saving (byte-exact splices) and mesh simplification: no processes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from live_helpers import DEMO_SKILL, write_demo_skill
from standing_skills import STANCE

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.geometry import decode, encode
from wbosc.behaviors.runtime.save_gains import TunedGains, save_gains
from wbosc.controller.mujoco_geometry import cluster_vertices
from wbosc.controller.plant import BodyMesh


def _command(**fields):
    return protocol.parse_command(protocol.decode(protocol.encode({"id": "a", "sent": 1.0, **fields})))


def test_keys_are_versioned_and_per_session():
    keys = protocol.Keys("lab")
    assert keys.telemetry == "wbosc/v1/lab/telemetry"
    assert keys.cmd == "wbosc/v1/lab/cmd" and keys.teleop == "wbosc/v1/lab/teleop"
    assert keys.engine_alive == "wbosc/v1/lab/alive/engine"
    with pytest.raises(protocol.ProtocolError):
        protocol.Keys("a/b")


@pytest.mark.parametrize("payload", [
    b'{"v":1,"id":"a","op":"set_gains","task":"com","kp":NaN}',
    b'{"v":1,"id":"a","op":"set_gains","task":"com","kp":Infinity}',
    b'{"v":1,"id":"a","op":"set_goal","task":"hand","value":[0,-Infinity,1]}',
    b'not json',
    b'[1, 2]',
    b'{"v":2,"id":"a","op":"pause"}',
    b'{"v":true,"id":"a","op":"pause"}',
    b'{"v":1.0,"id":"a","op":"pause"}',
    b'{"v":1,"id":"a","op":"ping","op":"pause"}',
    b'{"v":1,"id":"a","op":"set_goal","task":"com","value":[0,0,0.7],"x":{"k":1,"k":2}}',
    b"[" * 3000,
    b'{"v":1,"id":"a","op":"set_gains","task":"com","kp":' + b"9" * 400 + b"}",
    b'{"v":1,"id":"a","sent":' + b"9" * 400 + b',"op":"ping"}',
    b'{"v":1,"id":"a","op":"set_goal","task":"com","value":[' + b"9" * 5000 + b"]}",
    b'{"v":1,"id":"a","op":"set_goal","task":"com","value":' + b"[" * 900 + b"]" * 900 + b"}",
])
def test_malformed_and_non_finite_payloads_are_refused(payload):
    with pytest.raises(protocol.ProtocolError):
        protocol.parse_command(protocol.decode(payload))


@pytest.mark.parametrize("fields", [
    {"op": "set_gains", "task": "com", "kp": -1.0},
    {"op": "set_gains", "task": "com", "kp": 1e9},
    {"op": "set_gains", "task": "com", "kp": "400"},
    {"op": "set_gains", "task": "com", "kp": True},
    {"op": "set_gains", "task": "com"},
    {"op": "set_gains", "task": "", "kp": 1.0},
    {"op": "set_goal", "task": "hand", "value": [0.0, 1e6, 0.0]},
    {"op": "set_goal", "task": "hand", "value": []},
    {"op": "step_by_step", "on": "yes"},
    {"op": "explode"},
])
def test_out_of_range_and_malformed_fields_are_refused(fields):
    with pytest.raises(protocol.ProtocolError):
        _command(**fields)


@pytest.mark.parametrize("fields, reason", [
    ({"kp": -0.1}, "'kp' = -0.1 is out of range [0, 10]"),
    ({"ki": 1e4}, "'ki' = 10000 is out of range [0, 1000]"),
    ({"limit": "20"}, "'limit' must be a number, got '20'"),
    ({"kp": float("nan")}, "non-finite number NaN is not allowed"),
    ({}, "set_internal_force_gains needs one of 'kp', 'ki', 'limit'"),
])
def test_internal_force_gains_out_of_range_are_refused_with_a_reason(fields, reason):
    payload = json.dumps({"v": 1, "id": "a", "op": "set_internal_force_gains", **fields}).encode()
    with pytest.raises(protocol.ProtocolError) as refused:
        protocol.parse_command(protocol.decode(payload))
    assert str(refused.value) == reason


def test_refusals_quote_only_a_short_preview():
    with pytest.raises(protocol.ProtocolError) as refused:
        _command(op="set_gains", task="t" * 100_000, kp=1.0)
    assert len(str(refused.value)) < 200
    assert len(protocol.event("rejected", "a", "x" * 10_000)["message"]) == protocol.MAX_EVENT_TEXT
    assert protocol.message_id_of(b"[" * 3000) is None and protocol.message_id_of(b'{"id":"a","v":NaN}') == "a"


def test_valid_commands_parse_to_plain_values():
    command = _command(op="set_gains", task="com", kp=[100, 200.5, 300], kd=20)
    assert command.op == "set_gains" and command.args == {"task": "com", "kp": [100.0, 200.5, 300.0], "kd": 20.0}
    assert _command(op="force_transition", to="reach").args == {"to": "reach"}
    assert _command(op="set_internal_force_gains", kp=0.3, ki=30, limit=None).args == {"kp": 0.3, "ki": 30.0}
    assert _command(op="confirm").args == {}
    assert _command(op="set_gains", task="squeeze", ki=30).args == {"task": "squeeze", "ki": 30.0}
    assert _command(op="set_tension", pair="a-b", value=-12.5).args == {"pair": "a-b", "value": -12.5}
    for bad in ({"op": "set_tension", "pair": "a-b", "value": 1e4}, {"op": "set_tension", "pair": "a-b"},
                {"op": "set_tension", "value": 1.0}, {"op": "set_gains", "task": "t", "ki": -1}):
        with pytest.raises(protocol.ProtocolError):
            _command(**bad)


def test_teleop_keys_and_bounds():
    message = protocol.teleop_for_key("box", "u", step=0.02)
    step = protocol.parse_teleop(protocol.decode(protocol.encode(message)))
    assert step.target == "box" and step.delta == (0.0, 0.0, 0.02) and step.yaw == 0.0
    assert protocol.teleop_for_key("box", "N", yaw_step=0.1)["yaw"] == pytest.approx(0.1)
    with pytest.raises(protocol.ProtocolError):
        protocol.teleop_for_key("box", "W")  # the viewer's camera key, not a teleop key
    with pytest.raises(protocol.ProtocolError):
        protocol.teleop_for_key("box", "I", step=1.0)
    too_far = {"v": 1, "id": "a", "target": "box", "delta": [0.0, 0.0, 5.0], "yaw": 0.0}
    with pytest.raises(protocol.ProtocolError):
        protocol.parse_teleop(too_far)


def test_encode_refuses_non_finite_numbers():
    with pytest.raises(protocol.ProtocolError):
        protocol.encode({"x": float("nan")})


def test_save_gains_changes_only_gain_lines(tmp_path):
    path = write_demo_skill(tmp_path)
    tuned = {
        ("stand", "com"): TunedGains(np.full(3, 500.0), np.full(3, 2 * np.sqrt(500.0))),
        ("stand", "right_hand"): TunedGains(np.full(3, 120.0), np.full(3, 30.0)),
        ("reach", "right_hand"): TunedGains(np.full(3, 250.0), np.full(3, 2 * np.sqrt(250.0))),
        ("stand", "posture"): TunedGains(np.full(29, 60.5), np.full(29, 2 * np.sqrt(60.5))),
    }
    summary = save_gains(path, tuned)
    assert "stand/com: kp = 500" in summary
    old, new = DEMO_SKILL.splitlines(), path.read_text().splitlines()
    assert "        kp: 500   # CoM stiffness" in new  # comment and its column kept
    assert [line for line in new if line not in old] == [
        "        kp: 500   # CoM stiffness", "        kp: 120", "        kd: 30", "      kp: 60.5", "        kp: 250"]
    assert [line for line in old if line not in new] == [
        "        kp: 400   # CoM stiffness", "      kp: 50", "        kp: 200"]
    skill = load_skill(path)
    assert skill.states["stand"].task("right_hand").kd == pytest.approx(30.0)
    assert skill.states["reach"].task("right_hand").kp == pytest.approx(250.0)


SAVE_SKILL = """\
# Saving gains must change these gains and nothing else.
robot: g1
name: save_demo
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    timeout: null
    tasks:
      - {name: com, type: com, kp: 400}   # a flow mapping
      - name: pelvis
        type: orientation
        frame: pelvis
        kp: [400, 400, 400]
        kd: 40
      - name: right_hand
        type: position
        frame: right_hand   # no gains written: defaults
    posture: {kp: 50}
    transitions:
      - to: done
        when: {all: [{after: 2.0}, {event: release}]}
  done:
    base: stand
    transitions: []
terminal: [done]
"""
SAVED_SKILL = (SAVE_SKILL.replace("kp: 400}   # a flow", "kp: 512}   # a flow")
               .replace("kp: [400, 400, 400]\n        kd: 40", "kp: [450, 450, 460.5]\n        kd: 41")
               .replace("type: position\n", "type: position\n        kp: 120\n        kd: 30\n")
               .replace("posture: {kp: 50}", "posture: {kp: 60, kd: 9}"))


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_save_gains_changes_only_the_gain_values_byte_for_byte(tmp_path, newline):
    real = tmp_path / "real"
    real.mkdir()
    target = real / "save_demo.yaml"
    target.write_bytes(SAVE_SKILL.replace("\n", newline).encode())
    target.chmod(0o640)
    link = tmp_path / "skill.yaml"
    link.symlink_to(target)
    tuned = {
        ("stand", "com"): TunedGains(np.full(3, 512.0), np.full(3, 2 * np.sqrt(512.0))),
        ("stand", "pelvis"): TunedGains(np.array([450.0, 450.0, 460.5]), np.full(3, 41.0)),
        ("stand", "right_hand"): TunedGains(np.full(3, 120.0), np.full(3, 30.0)),
        ("stand", "posture"): TunedGains(np.full(29, 60.0), np.full(29, 9.0)),
    }
    summary = save_gains(link, tuned)
    assert link.is_symlink() and link.resolve() == target, "the link was replaced by a plain file"
    assert target.read_bytes() == SAVED_SKILL.replace("\n", newline).encode(), summary
    assert oct(target.stat().st_mode & 0o777) == "0o640"
    assert [p.name for p in real.iterdir()] == ["save_demo.yaml"]  # no temporary file left


INTERNAL_SKILL = SAVE_SKILL.replace("    posture: {kp: 50}\n",
                                    "    posture: {kp: 50}\n    internal_forces:\n      kp: 0.3   # PI\n"
                                    "      ki: 30.0\n")


def test_save_gains_replaces_the_internal_force_gains_the_file_writes(tmp_path):
    """kp and ki are written in the state (the inheriting ``done`` shares them): replaced byte for
    byte; ``limit`` is not written: reported as skipped, not inserted."""
    path = tmp_path / "internal.yaml"
    path.write_text(INTERNAL_SKILL)
    summary = save_gains(path, {}, {"stand": {"kp": 0.45, "ki": 12.0, "limit": 15.0}})
    assert path.read_text() == (INTERNAL_SKILL.replace("kp: 0.3   # PI", "kp: 0.45   # PI")
                                .replace("ki: 30.0", "ki: 12.0"))
    assert "stand/internal_forces: kp = 0.45 (line 21)" in summary
    assert "skipped stand/internal_forces: limit is not written in the file" in summary
    done = load_skill(path).states["done"].internal_forces
    assert (done.kp, done.ki, done.limit) == (0.45, 12.0, 20.0)


def test_save_gains_with_nothing_tuned_writes_nothing(tmp_path):
    path = write_demo_skill(tmp_path)
    assert "nothing to save" in save_gains(path, {})
    assert path.read_text() == DEMO_SKILL


def test_mesh_clustering_and_wire_round_trip():
    grid = np.stack(np.meshgrid(np.linspace(0, 0.1, 21), np.linspace(0, 0.1, 21)), -1).reshape(-1, 2)
    vertices = np.column_stack([grid, np.zeros(len(grid))])
    faces = np.array([[i * 21 + j, i * 21 + j + 1, (i + 1) * 21 + j] for i in range(20) for j in range(20)])
    merged_vertices, merged_faces = cluster_vertices(vertices, faces, 0.02)
    assert len(merged_faces) < len(faces) / 4 and merged_faces.max() < len(merged_vertices)
    body = BodyMesh("plate", 3, merged_vertices.astype(np.float32), merged_faces.astype(np.uint32),
                    (1.0, 0.5, 0.0, 1.0))
    (decoded,) = decode(encode([body]))
    assert decoded.name == "plate" and decoded.body_id == 3 and decoded.rgba == (1.0, 0.5, 0.0, 1.0)
    np.testing.assert_array_equal(decoded.faces, body.faces)
    np.testing.assert_allclose(decoded.vertices, body.vertices)
    assert json.loads(encode([body]))["v"] == protocol.PROTOCOL_VERSION


INHERITED_SKILL = f"""\
robot: g1
name: inherited
initial_state: lift
states:
  stand:
    abstract: true
{STANCE}  lift:
    base: stand
    tasks:
      - {{name: pelvis, kp: 300.0}}
    transitions:
      - {{to: hold, when: {{event: go}}}}
  hold:
    base: lift
    transitions: []
terminal: []
"""


def test_save_gains_writes_only_what_was_changed_where_the_tuned_state_defines_it(tmp_path):
    """The issue's case: tuned in ``lift`` (and kept by ``hold``), defined in the abstract ``stand``."""
    path = tmp_path / "inherited.yaml"
    path.write_text(INHERITED_SKILL)
    summary = save_gains(path, {
        ("lift", "com"): TunedGains(kp=np.full(3, 350.0)),  # written in the base: gets lift's own entry
        ("lift", "pelvis"): TunedGains(kp=np.full(3, 320.0), kd=None),  # lift's own entry: 300.0 -> 320.0
        ("hold", "pelvis"): TunedGains(kp=np.full(3, 330.0)),  # inherited, and hold has no tasks list: skipped
    })
    text = path.read_text()
    assert text == INHERITED_SKILL.replace("      - {name: pelvis, kp: 300.0}\n",
                                           "      - {name: pelvis, kp: 320.0}\n      - {name: com, kp: 350}\n"), text
    assert "also changes hold, which inherit it" in summary, summary
    assert "added '- {name: com, kp: 350}' to the tasks of 'lift'" in summary
    assert "skipped hold/pelvis kp: written in a base state" in summary
    skill = load_skill(path)
    assert skill.states["stand"].task("com").kp == 400.0 and skill.states["hold"].task("com").kp == 350.0
    assert "kd" not in skill.states["lift"].task("com").locations  # no key nobody changed
