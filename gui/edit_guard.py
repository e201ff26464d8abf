"""When telemetry may overwrite an input widget that a user edits: the panels' shared rule.

viser applies a browser's edit to the widget's handle on its event loop and runs the widget's
``on_update`` callback later, on a thread pool. A telemetry update in between used to assign the
engine's (old) value to the handle, and the callback then read and sent that instead of the edit
(measured on a loaded machine: a tension typed as 15 N was sent as 0 N). So telemetry assigns a
widget only while it still shows what telemetry last assigned. A widget that a client changed is
left alone until the callback has sent the edit (:meth:`EditGuard.edited`) and telemetry shows
the sent value, or for at most :data:`EDIT_LIMIT` seconds: an edit the engine rejected (or that
was lost) then gives way to the engine's value.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Hashable
from typing import Any, Protocol

#: Longest a widget keeps a user's edit that telemetry has not confirmed (s).
EDIT_LIMIT = 3.0


class ValueHandle(Protocol):
    """A viser input handle (slider, number, checkbox...): all the guard needs of it."""

    @property
    def value(self) -> Any: ...  # assigned too, through a setter of viser's that mypy takes for read-only


class EditGuard:
    """Telemetry-to-widget assignments for one panel's widgets, keyed by a name per widget."""

    def __init__(self, limit: float = EDIT_LIMIT) -> None:
        self._limit = limit
        self._lock = threading.Lock()
        self._assigned: dict[Hashable, Any] = {}  # what telemetry last put in each widget
        self._pending: dict[Hashable, tuple[float, Any]] = {}  # since when, value sent (None: not yet sent)

    def edited(self, key: Hashable, sent: Any) -> None:
        """The user's edit of widget ``key`` was sent as ``sent`` (call it from the widget's callback)."""
        with self._lock:
            self._pending[key] = (time.monotonic(), sent)

    def track(self, key: Hashable, handle: ValueHandle) -> None:
        """A new widget ``key`` was just created showing the engine's value: start from it."""
        with self._lock:
            self._assigned[key] = handle.value
            self._pending.pop(key, None)

    def assign(self, key: Hashable, handle: ValueHandle, value: Any) -> None:
        """``handle.value = value`` from telemetry, unless a user's edit of it is in flight."""
        now = time.monotonic()
        with self._lock:
            pending = self._pending.get(key)
            if pending is None and key in self._assigned and handle.value != self._assigned[key]:
                pending = self._pending[key] = (now, None)  # a client changed it: its callback has not run yet
            if pending is not None:
                since, sent = pending
                if (sent is None or value != sent) and now - since < self._limit:
                    return
                del self._pending[key]
            if handle.value != value:
                handle.value = value  # type: ignore[misc]  # viser handles have a setter (ValueHandle)
            self._assigned[key] = handle.value
