"""Task types by name, found in ``primitives/tasks``: adding a task type = adding one module there.

Every module of :mod:`wbosc.primitives.tasks` is imported once; each :class:`~wbosc.primitives.task.Task`
subclass it defines with its own ``TYPE`` is registered under that name (helpers and abstract
bases without a ``TYPE``, such as the distance-task base, are not). The schema, validation, the
runner and the GUI read task types from here only.
"""

from __future__ import annotations

import importlib
import pkgutil

from wbosc.primitives import tasks
from wbosc.primitives.task import Task


def discover_task_types() -> dict[str, type[Task]]:
    """``{TYPE: class}`` of every task type defined in a module of ``primitives/tasks``."""
    found: dict[str, type[Task]] = {}
    for module_info in sorted(pkgutil.iter_modules(tasks.__path__), key=lambda info: info.name):
        module = importlib.import_module(f"{tasks.__name__}.{module_info.name}")
        for value in vars(module).values():
            if (isinstance(value, type) and issubclass(value, Task) and value.__module__ == module.__name__
                    and "TYPE" in vars(value)):
                if value.TYPE in found:
                    raise TypeError(f"task type '{value.TYPE}' is defined twice: {found[value.TYPE].__module__} "
                                    f"and {module.__name__}")
                found[value.TYPE] = value
    return found


TASK_TYPES: dict[str, type[Task]] = discover_task_types()
