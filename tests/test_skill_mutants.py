"""Typos in real skills never crash: the shipped skills, mutated as a user's edits would (a line
deleted or duplicated, a word or number swapped, a list one longer, a stray character, an indent
changed), give ``file:line:col`` problems from ``check_skill``, never an exception; and every
mutant it accepts runs, through every one of its states, without raising. Real files' text, the
real loader, runner, engine and MuJoCo. (Finding, this way, a state without contacts, a sinusoid
amplitude of the wrong length and an unused template that is not a mapping, which all raised.)"""

from __future__ import annotations

import random
import re
from pathlib import Path

from wbosc.behaviors.format.loader import check_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILLS = sorted((Path(__file__).resolve().parents[1] / "yaml_skills").glob("*.yaml"))
NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?")
REPLACEMENTS = ["-1", "0", "1e9", "nan", ".inf", "-0.0", "1e-12", "abc", "[]", "{}", "null", "3"]
MUTANTS = 400
PROBLEM = re.compile(r"^.+:\d+:\d+: (error|warning): ")


def mutate(text: str, rng: random.Random) -> str:
    """One edit of one line, of a kind a typo makes."""
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    kind = rng.choice(["delete", "duplicate", "number", "word", "indent", "character", "longer list"])
    if kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "number" and (numbers := list(NUMBER.finditer(lines[i]))):
        found = rng.choice(numbers)
        lines[i] = lines[i][:found.start()] + rng.choice(REPLACEMENTS) + lines[i][found.end():]
    elif kind == "word" and (words := re.findall(r"[A-Za-z_]+", lines[i])):
        lines[i] = lines[i].replace(rng.choice(words), rng.choice(re.findall(r"[A-Za-z_]+", text)), 1)
    elif kind == "indent":
        lines[i] = "  " + lines[i] if rng.random() < 0.5 else lines[i].lstrip()
    elif kind == "character" and lines[i]:
        j = rng.randrange(len(lines[i]))
        lines[i] = lines[i][:j] + rng.choice(":[]{},-#&*!|>'\"%@`") + lines[i][j:]
    elif kind == "longer list":
        lines[i] = re.sub(r"\[([^\]]*)\]", lambda m: "[" + m.group(1) + ", 0.0]", lines[i], count=1)
    return "\n".join(lines)


def test_mutated_shipped_skills_give_problems_or_run_through_every_state() -> None:
    rng = random.Random(20261215)
    texts = {path: path.read_text() for path in SKILLS}
    accepted = ran = 0
    for _ in range(MUTANTS):
        path = rng.choice(SKILLS)
        text = texts[path]
        for _ in range(rng.choice([1, 1, 2])):
            text = mutate(text, rng)
        skill, problems = check_skill(path, text=text)  # must not raise
        for problem in problems:
            assert PROBLEM.match(str(problem)), str(problem)
        if skill is None:
            assert any(problem.severity == "error" for problem in problems)
            continue
        accepted += 1
        if text == texts[path]:
            continue
        runner = BehaviorRunner(skill, seed=0)
        for _ in range(5):
            runner.tick()
        for name, state in skill.states.items():
            if not state.abstract:
                runner.force_transition(name)
                for _ in range(3):
                    runner.tick()
        ran += 1
    assert accepted > 20 and ran > 10, (accepted, ran)  # the edits do reach the runner
