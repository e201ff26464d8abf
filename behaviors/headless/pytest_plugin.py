"""pytest plugin (entry point ``pytest11: wbosc``): skill files with expectations are tests.

``pytest yaml_skills/`` (or any folder of skills) collects every skill file (``.yaml`` / ``.yml``
with top-level ``states:`` and ``expect:``) as test items: one for the skill as written and one
per case of its own ``sweep:`` block (``stand[push.magnitude=40]``). An item runs the skill
headless in the test process (:func:`~wbosc.behaviors.headless.case.run_case`) and passes when the
run completes and meets every expectation; a failure lists each failed expectation with its
``file:line``, the measured value against the bound, and the run's output folder (``metrics.json``,
``log.csv``, plots). ``--junitxml`` (pytest's own) gives CI its report; ``-n auto`` (pytest-xdist)
runs the skills in parallel. A skill file with errors is a failed item listing them (file:line:col).

Sweep files (``skill: PATH`` + ``sweep:``, for ``wbosc sweep``) ask questions whose cases may fail
by design (the largest push survived): collected only with ``--wbosc-sweep-files``.

Options: ``--wbosc-out DIR`` (run folders, default ``<rootdir>/runs/pytest/``), ``--wbosc-duration S``
(simulated seconds a run may take at most, default the sweep's or 60). The plugin imports nothing
of wbosc until it collects a skill: pytest runs that have none pay nothing for it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from _pytest._code.code import TerminalRepr

#: A top-level key at the start of a line (skills are block mappings at the top).
_TOP_KEY = re.compile(r"^(states|expect|skill|sweep):", re.MULTILINE)
MAX_CANDIDATE_BYTES = 1 << 20  # as the skill reader's limit


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("wbosc", "wbosc skills as tests")
    group.addoption("--wbosc-out", metavar="DIR", default=None,
                    help="folder for the skills' run folders (default <rootdir>/runs/pytest)")
    group.addoption("--wbosc-duration", metavar="S", type=float, default=None,
                    help="simulated seconds a skill may run at most (default the sweep's, else 60)")
    group.addoption("--wbosc-sweep-files", action="store_true",
                    help="also collect sweep files (skill: + sweep:), one test per case")


def _top_keys(path: Path) -> set[str]:
    try:
        if path.stat().st_size > MAX_CANDIDATE_BYTES:
            return set()
        return set(_TOP_KEY.findall(path.read_text(encoding="utf-8", errors="replace")))
    except OSError:
        return set()


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    if file_path.suffix not in (".yaml", ".yml"):
        return None
    keys = _top_keys(file_path)
    if {"states", "expect"} <= keys or ({"skill", "sweep"} <= keys and parent.config.getoption("wbosc_sweep_files")):
        return SkillFile.from_parent(parent, path=file_path)
    return None


class SkillFile(pytest.File):
    """A skill (or sweep) file: its items."""

    def collect(self):
        from wbosc.behaviors.format.loader import SkillError, load_skill  # noqa: PLC0415 (pytest starts light)
        from wbosc.behaviors.format.sweep_file import is_sweep_file, load_sweep_target  # noqa: PLC0415 (as above)
        from wbosc.behaviors.format.sweeps import case_label  # noqa: PLC0415 (as above)

        try:
            if is_sweep_file(self.path.read_text(encoding="utf-8")):
                skill, target = load_sweep_target(self.path)
                sweep, expectations, cases = target.sweep, target.expectations, target.sweep.cases()
            else:
                skill = load_skill(self.path)
                sweep, expectations = skill.sweep, None
                cases = [None] + (skill.sweep.cases() if skill.sweep is not None else [])
        except SkillError as exc:
            yield BrokenSkill.from_parent(self, name=self.path.stem, problems=str(exc))
            return
        for index, case in enumerate(cases):
            name = skill.name if case is None else f"{skill.name}[{case_label(case, sweep.parameters) or index}]"
            yield SkillItem.from_parent(self, name=name, skill=skill, case=case, index=index,
                                        expectations=expectations, duration=sweep.duration if sweep else None)


class BrokenSkill(pytest.Item):
    """A skill file that does not load: fails with its problems."""

    def __init__(self, *, problems: str, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]  # pytest's node arguments, passed through
        self.problems = problems

    def runtest(self) -> None:
        raise SkillFailed(f"{self.path} does not load:\n{self.problems}")

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: object = None) -> str | TerminalRepr:
        return str(excinfo.value) if isinstance(excinfo.value, SkillFailed) else super().repr_failure(excinfo)

    def reportinfo(self) -> tuple[Path, int, str]:
        return self.path, 0, f"skill file {self.path.name}"


class SkillFailed(Exception):
    """A skill run that did not complete or missed an expectation; the message is the report."""


class SkillItem(pytest.Item):
    """One headless run of a skill (as written: ``case`` None, or one case of its sweep)."""

    def __init__(self, *, skill: object, case: dict | None, index: int, expectations: tuple | None,
                 duration: float | None, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]  # pytest's node arguments, passed through
        self.skill, self.case, self.index = skill, case, index
        self.expectations, self.duration = expectations, duration

    def _out(self) -> Path:
        base = self.config.getoption("wbosc_out")
        root = Path(base) if base else self.config.rootpath / "runs" / "pytest"
        relative = self.path.relative_to(self.config.rootpath) if self.path.is_relative_to(self.config.rootpath) \
            else Path(self.path.name)
        folder = relative.with_suffix("") / ("nominal" if self.case is None else f"case-{self.index}")
        return root / folder

    def runtest(self) -> None:
        from wbosc.behaviors.headless.case import run_case  # noqa: PLC0415 (the engine loads only when a case runs)

        out = self._out()
        duration = self.config.getoption("wbosc_duration") or self.duration
        result = run_case(self.skill, self.index, self.case or {}, out, duration=duration,  # type: ignore[arg-type]  # skill: a loaded Skill (typed object: pytest starts light)
                          expectations=self.expectations, keep="all")
        self.user_properties.append(("run_folder", str(out)))
        if result.exit_code == 0:  # completed, every expectation met
            return
        metrics = result.metrics
        lines = [f"{self.name}: {'an error stopped the run' if result.error else _verdict(metrics)} "
                 f"(exit code {result.exit_code}); run folder: {out} (metrics.json, log.csv, plots)"]
        if result.error:
            lines.append(f"  {result.error}")
        failed = [o for o in metrics.get("expectations", []) if not o["passed"]]
        if failed:
            lines.append(f"{len(failed)} of {len(metrics['expectations'])} expectations failed:")
        for outcome in failed:
            lines.append(f"  {outcome['location']}: {outcome['expectation']}: {outcome['verdict']}")
        if self.case:
            lines.append(f"case {self.index}: {self.case}")
        raise SkillFailed("\n".join(lines))

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: object = None) -> str | TerminalRepr:
        return str(excinfo.value) if isinstance(excinfo.value, SkillFailed) else super().repr_failure(excinfo)

    def reportinfo(self) -> tuple[Path, int, str]:
        return self.path, 0, f"skill {self.name}"


def _verdict(metrics: dict) -> str:
    if metrics.get("completed"):
        return f"completed in {metrics['sim_time_s']:.3f} s (final state {metrics['final_state']})"
    if metrics.get("safety"):
        return f"stopped in safe mode ({metrics['safety']['reason']}) at {metrics['sim_time_s']:.3f} s"
    failure = metrics.get("failure") or "the duration ran out"
    return f"not completed: {failure} (final state {metrics.get('final_state')})"

