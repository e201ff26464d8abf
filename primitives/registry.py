"""Task types by name, found in ``primitives/tasks``: adding a task type = adding one module there.

Every module of :mod:`wbosc.primitives.tasks` is imported once; each :class:`~wbosc.primitives.task.Task`
subclass it defines with its own ``TYPE`` is registered under that name (helpers and abstract
bases without a ``TYPE``, such as the distance-task base, are not). The schema, validation, the
runner and the GUI read task types from here only.
"""

from __future__ import annotations

from wbosc.primitives import tasks
from wbosc.primitives.discovery import discover
from wbosc.primitives.task import Task


def discover_task_types() -> dict[str, type[Task]]:
    """``{TYPE: class}`` of every task type defined in a module of ``primitives/tasks``."""
    return discover(tasks, Task, "TYPE", "task type")  # type: ignore[type-abstract]  # Task: the base to filter by


TASK_TYPES: dict[str, type[Task]] = discover_task_types()
