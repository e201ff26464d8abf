"""A recorded run drawn over another one: its robot as a translucent ghost, its curves at a time.

The replay draws a fork's recording over the recorded run (``wbosc replay --fork-at``); a live
fork's GUI (``wbosc replay --fork-at T --live``) draws the recording it was forked from over the
live engine, at the engine's time, so the new run is seen against the old one as it goes.
"""

from __future__ import annotations

import viser

from wbosc.behaviors.recording.reader import Recording

GHOST_COLOR = (90, 170, 255)
GHOST_OPACITY = 0.35
#: Appended to a recorded curve's name where it is plotted beside live ones.
RECORDED_SUFFIX = " (recorded)"


class GhostView:
    """The robot and objects of ``recording`` as translucent meshes, posed at a time."""

    def __init__(self, server: viser.ViserServer, recording: Recording) -> None:
        self.recording = recording
        self.handles = [server.scene.add_mesh_simple(f"/ghost/{mesh.body_id}_{mesh.name}", mesh.vertices, mesh.faces,
                                                     color=GHOST_COLOR, opacity=GHOST_OPACITY, visible=False)
                        for mesh in recording.meshes()]

    def show(self, at: float) -> None:
        """Pose the ghost as recorded at ``at``; hidden outside the recording."""
        inside = self.recording.start_time <= at <= self.recording.end_time
        if inside:
            cells = self.recording.frame(at).cells
            for handle, position, quat in zip(self.handles, cells["body_pos"], cells["body_quat"]):
                handle.position, handle.wxyz = position, quat
        for handle in self.handles:
            if handle.visible != inside:
                handle.visible = inside

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()


def recorded_curves(recording: Recording, at: float) -> dict[str, dict[str, float]]:
    """What the live plots draw, as recorded at ``at`` (``errors``: each task's error norm,
    ``forces``: each contact's normal force), the names suffixed :data:`RECORDED_SUFFIX`; empty
    outside the recording."""
    if not recording.start_time <= at <= recording.end_time:
        return {"errors": {}, "forces": {}}
    frame = recording.frame(at)
    cells, layout = frame.cells, frame.layout
    return {"errors": {name + RECORDED_SUFFIX: float(cells[f"err:{name}"]) for name, *_ in layout.get("tasks", [])},
            "forces": {name + RECORDED_SUFFIX: float(cells["normal_force"][i])
                       for i, name in enumerate(layout.get("contacts", []))}}
