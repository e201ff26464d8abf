"""A recorded run drawn over another one: its robot as a translucent ghost, its curves at a time.

The replay draws a fork's recording over the recorded run (``wbosc replay --fork-at``); a live
fork's GUI (``wbosc replay --fork-at T --live``) draws the recording it was forked from over the
live engine, at the engine's time, so the new run is seen against the old one as it goes.
"""

from __future__ import annotations

import viser

from wbosc.behaviors.recording.reader import Frame, Recording

GHOST_COLOR = (90, 170, 255)
GHOST_OPACITY = 0.35
#: Appended to a recorded curve's name where it is plotted beside live ones.
RECORDED_SUFFIX = " (recorded)"


def recorded_frame(recording: Recording, at: float) -> Frame | None:
    """The recorded sample at ``at`` (None outside the recording): decoded once, drawn by both
    :class:`GhostView` and :func:`recorded_curves`."""
    return recording.frame(at) if recording.start_time <= at <= recording.end_time else None


class GhostView:
    """The robot and objects of a recording as translucent meshes, posed at a recorded sample."""

    def __init__(self, server: viser.ViserServer, recording: Recording) -> None:
        self.recording = recording
        self.handles = [server.scene.add_mesh_simple(f"/ghost/{mesh.body_id}_{mesh.name}", mesh.vertices, mesh.faces,
                                                     color=GHOST_COLOR, opacity=GHOST_OPACITY, visible=False)
                        for mesh in recording.meshes()]

    def show(self, at: float) -> None:
        """Pose the ghost as recorded at ``at``; hidden outside the recording."""
        self.show_frame(recorded_frame(self.recording, at))

    def show_frame(self, frame: Frame | None) -> None:
        """Pose the ghost as in ``frame`` (a sample of its recording); None hides it."""
        if frame is not None:
            for handle, position, quat in zip(self.handles, frame.cells["body_pos"], frame.cells["body_quat"]):
                handle.position, handle.wxyz = position, quat
        for handle in self.handles:
            if handle.visible != (frame is not None):
                handle.visible = frame is not None

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()


def recorded_curves(frame: Frame | None) -> dict[str, dict[str, float]]:
    """What the live plots draw, as recorded in ``frame`` (``errors``: each task's error norm,
    ``forces``: each contact's normal force; none without a frame)."""
    if frame is None:
        return {"errors": {}, "forces": {}}
    cells, layout = frame.cells, frame.layout
    return {"errors": {name: float(cells[f"err:{name}"]) for name, *_ in layout.get("tasks", [])},
            "forces": {name: float(cells["normal_force"][i]) for i, name in enumerate(layout.get("contacts", []))}}
