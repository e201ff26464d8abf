"""Classes found by name in the modules of a package: how task types, transition conditions and
goal kinds are registered (one module each, no list to edit)."""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType
from typing import TypeVar

T = TypeVar("T")


def discover(package: ModuleType, base: type[T], name_attribute: str, what: str) -> dict[str, type[T]]:
    """``{name: class}`` of every subclass of ``base`` that a module of ``package`` defines with its
    own ``name_attribute`` (modules imported in name order; helpers and abstract bases without the
    attribute are skipped); ``what`` names the kind in the error raised when two classes claim one
    name."""
    found: dict[str, type[T]] = {}
    for module_info in sorted(pkgutil.iter_modules(package.__path__), key=lambda info: info.name):
        module = importlib.import_module(f"{package.__name__}.{module_info.name}")
        for value in vars(module).values():
            if (isinstance(value, type) and issubclass(value, base) and value.__module__ == module.__name__
                    and name_attribute in vars(value)):
                name = getattr(value, name_attribute)
                if name in found:
                    raise TypeError(f"{what} '{name}' is defined twice: {found[name].__module__} "
                                    f"and {module.__name__}")
                found[name] = value
    return found
