"""What the ramp and the sinusoid share: ``{KEY: {arguments}}``, a function of time in state."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

from wbosc.behaviors.format.goal_kind import GoalKind
from wbosc.behaviors.format.schema_refs import described


class Trajectory(GoalKind):
    """Base of the trajectories (not a goal kind itself: no ``KEY``): written ``{KEY: {...}}``
    with the keys of ``ARGUMENTS`` (key: description), ``REQUIRED`` among them."""

    TRAJECTORY = True
    ARGUMENTS: ClassVar[dict[str, str]]
    REQUIRED: ClassVar[tuple[str, ...]]

    @classmethod
    @abstractmethod
    def argument_schemas(cls, endpoint: dict) -> dict[str, dict]:
        """JSON Schema of each argument, given the schema of an end point."""

    @classmethod
    def schema(cls, endpoint: dict, constant: dict) -> dict:
        schemas = cls.argument_schemas(endpoint)
        return {
            "type": "object",
            "properties": {cls.KEY: {
                "type": "object",
                "description": cls.DESCRIPTION,
                "properties": {key: described(schemas.get(key, {}), text) for key, text in cls.ARGUMENTS.items()},
                "required": list(cls.REQUIRED),
                "additionalProperties": False,
            }},
            "required": [cls.KEY],
            "additionalProperties": False,
        }
