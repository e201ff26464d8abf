"""Forks of a recorded run (real MuJoCo): with no edit the fork reproduces the recorded torques bit
for bit from the fork point on, and says how many physics checkpoints it matched on the way; an
edited skill changes them from there."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.recording.fork import ForkError, resume_at, run_fork
from wbosc.behaviors.recording.reader import Recording

REACH = Path(__file__).resolve().parents[1] / "yaml_skills" / "reach.yaml"
FORK_AT = 0.6  # in 'look', before the transition to 'lift' at 0.673 s: the fork must reproduce it too


@pytest.fixture(scope="module")
def original(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("original")
    run_skill(load_skill(REACH), HeadlessOptions(REACH, duration=1.2, out=out, plots=False, quiet=True))
    return out


def _ticks(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    with Recording.open(path) as recording:
        blocks = recording.blocks()
        return (np.concatenate([b.arrays["tick"] for b in blocks]), np.concatenate([b.arrays["tau"] for b in blocks]),
                [t["to"] for t in recording.transitions])


def test_a_fork_without_an_edit_reproduces_the_recorded_torques_bit_for_bit(original, tmp_path):
    with Recording.open(original) as recording:
        fork = resume_at(recording, FORK_AT)
        assert fork.runner.time == pytest.approx(FORK_AT) and fork.runner.current_state == "look"
        assert fork.checked == 6  # the physics checkpoints at 0.001, 0.101, ... 0.501 s matched exactly
        forked = run_fork(fork, tmp_path / "fork", recording.skill_text)
    ticks, tau, states = _ticks(original)
    fork_ticks, fork_tau, fork_states = _ticks(forked)
    assert fork_ticks[0] == 601 and fork_ticks[-1] == ticks[-1]  # the same sample ticks from the fork on
    after = ticks >= 601
    assert np.array_equal(fork_ticks, ticks[after])
    assert np.array_equal(fork_tau, tau[after])  # float64 torques, bit for bit
    assert fork_states == ["look", "lift"] and states == ["look", "lift"]
    with Recording.open(forked) as recording:
        assert recording.info["mode"] == "fork" and recording.info["fork_time"] == pytest.approx(FORK_AT)


def test_an_edited_fork_goes_its_own_way_from_the_fork_point(original, tmp_path):
    text = REACH.read_text()
    edited_text = text.replace("kp: 400", "kp: 250", 1)
    assert edited_text != text
    edited = tmp_path / "reach.yaml"
    edited.write_text(edited_text)
    with Recording.open(original) as recording:
        fork = resume_at(recording, FORK_AT, load_skill(edited))
        assert "reloaded" in fork.reloaded
        forked = run_fork(fork, tmp_path / "fork", edited_text, until=0.8)
    ticks, tau, _ = _ticks(original)
    fork_ticks, fork_tau, _ = _ticks(forked)
    same = np.isin(ticks, fork_ticks)
    assert not np.array_equal(fork_tau, tau[same])


def test_a_fork_outside_the_recording_is_refused(original):
    with Recording.open(original) as recording, pytest.raises(ForkError, match="outside the recording"):
        resume_at(recording, 50.0)
