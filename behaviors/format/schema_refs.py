"""References to the skill schema's shared definitions, for the JSON Schema fragments that condition
and goal-kind modules write (:func:`~wbosc.behaviors.format.schema.build_schema` defines the names:
``number`` (a number or a ``$parameter``), ``vector3``, ``parameter``, ``contact``, ``condition``)."""

from __future__ import annotations


def ref(name: str) -> dict:
    """``{"$ref": "#/definitions/<name>"}``."""
    return {"$ref": f"#/definitions/{name}"}


def described(schema: dict, description: str) -> dict:
    """``schema`` with its ``description``."""
    return {**schema, "description": description}
