"""The support polygon of a set of contacts, and where a point lies with respect to it.

Static balance on contacts that all push on the floor needs the centre of mass above the convex
hull of the contact points (the support polygon, world x-y): the sole corners of flat contacts and
the centres of point contacts. Functions here take the contacts' world placements, so that the
same code serves the robot as it stands now (live goal checks) and as it stands at home (the
reach model, validation before a run).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from wbosc.controller.robot_description import ContactSurface


def support_points(contacts: Sequence[ContactSurface], placements: Sequence[pin.SE3]) -> np.ndarray:
    """World x, y of the support of ``contacts`` placed at ``placements`` (their contact frames):
    sole corners of flat contacts, centres of point contacts."""
    points = []
    for contact, placement in zip(contacts, placements, strict=True):
        if contact.kind == "flat" and contact.size is not None:
            for sx in (-0.5, 0.5):
                for sy in (-0.5, 0.5):
                    corner = np.array([sx * contact.size[0], sy * contact.size[1], 0.0])
                    points.append((placement.translation + placement.rotation @ corner)[:2])
        else:
            points.append(placement.translation[:2])
    return np.array(points).reshape(-1, 2)


def distance_outside(point: np.ndarray, points: np.ndarray) -> float:
    """Signed distance (m) of a 2-D point outside the convex hull of ``points`` (<= 0: inside, by
    how much). Fewer than three or collinear points: the distance to the nearest of them."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return float(np.min(np.linalg.norm(points - point, axis=1))) if len(points) else np.inf
    return float(np.max(hull.equations[:, :2] @ point + hull.equations[:, 2]))


def halfplanes(points: np.ndarray) -> np.ndarray | None:
    """``(k, 3)`` rows ``[n_x, n_y, d]`` of the hull's edges, ``n · p + d <= 0`` inside (unit
    normals); None when the points span no area (fewer than three, or collinear)."""
    try:
        return ConvexHull(points).equations
    except (QhullError, ValueError):
        return None


def pulled_inside(point: np.ndarray, edges: np.ndarray, centre: np.ndarray, margin: float) -> np.ndarray:
    """``point`` itself when it lies at least ``margin`` inside the polygon of ``edges``
    (:func:`halfplanes`), else the point where the segment from ``centre`` (a point that far
    inside) to it crosses into that band: a target that moves a centre of mass back to where it
    balances without pulling it further than needed along that line."""
    direction = point - centre
    reach = edges[:, :2] @ direction
    slack = -margin - (edges[:, :2] @ centre + edges[:, 2])  # >= 0: the centre is inside
    scale = 1.0
    for along, room in zip(reach, slack, strict=True):
        if along > 1e-12:
            scale = min(scale, max(room, 0.0) / along)
    return centre + scale * direction
