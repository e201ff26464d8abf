"""Where the experiments find the shipped skills: ``yaml_skills/`` of the source tree."""

from __future__ import annotations

from pathlib import Path

SKILLS_DIR = Path(__file__).resolve().parents[3] / "yaml_skills"
