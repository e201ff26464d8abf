"""The skill's state machine drawn as a graph (inline SVG), the active state highlighted.

The layout is computed once per skill (:class:`StateGraph`) with grandalf's Sugiyama layered
layout (states in layers from the initial state downwards, edge routes around the layers); each
render only changes colours: the active state filled, a transition waiting for confirmation in
orange. Parallel transitions between two states share one edge (their conditions joined);
``on_timeout`` edges are dashed; a transition to the same state is a loop on the node's right.
Every label shows its condition in full on hover (SVG ``<title>``).
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

from grandalf.graphs import Edge, Graph, Vertex
from grandalf.layouts import SugiyamaLayout

FONT = 12  # px
CHAR_WIDTH = 7.0  # px per character at FONT (estimate for box widths)
NODE_HEIGHT = 28.0
PADDING = 16.0
X_SPACE, Y_SPACE = 40.0, 56.0  # px between neighbouring states and between layers
LABEL_CHARS = 26  # edge labels longer than this are cut (the full text is the hover title)
ACTIVE_FILL, ACTIVE_TEXT = "#1c7ed6", "#ffffff"
NODE_FILL, NODE_STROKE = "#f1f3f5", "#868e96"
EDGE_COLOUR, PENDING_COLOUR = "#868e96", "#f08c00"


class _Box:
    """grandalf's vertex view: size in, centre out."""

    def __init__(self, w: float, h: float) -> None:
        self.w, self.h = w, h
        self.xy = (0.0, 0.0)


class _Route:
    """grandalf's edge view: the routed polyline."""

    def __init__(self) -> None:
        self.points: list[tuple[float, float]] = []

    def setpath(self, points: list[tuple[float, float]]) -> None:
        self.points = cast("list[tuple[float, float]]", [tuple(p) for p in points])  # grandalf's 2-d points


@dataclass
class _EdgeDrawing:
    source: str
    target: str
    label: str
    dashed: bool
    points: list[tuple[float, float]]


class StateGraph:
    """Layout of one skill's state machine (``info``: the engine's SKILL_INFO message)."""

    def __init__(self, info: dict) -> None:
        states: list[str] = list(info["states"])
        self.initial: str = info["initial_state"]
        self.terminal = set(info["terminal"])
        boxes = {name: _Box(CHAR_WIDTH * len(name) + 24.0, NODE_HEIGHT) for name in states}
        vertices = {name: Vertex(name) for name in states}
        for name, vertex in vertices.items():
            vertex.view = boxes[name]
        labels: dict[tuple[str, str], list[str]] = {}
        dashed: dict[tuple[str, str], bool] = {}
        for source, target, condition, confirm in info["transitions"]:
            if source not in vertices or target not in vertices:
                continue
            key = (source, target)
            labels.setdefault(key, []).append(condition + (" ⏸" if confirm else ""))
            dashed[key] = dashed.get(key, True) and condition == "timeout"
        routes: dict[tuple[str, str], _Route] = {}
        edges = []
        for source, target in labels:
            if source != target:
                edge = Edge(vertices[source], vertices[target])
                edge.view = routes.setdefault((source, target), _Route())
                edges.append(edge)
        graph = Graph(list(vertices.values()), edges)
        offset = 0.0
        for component in graph.C:  # each connected component laid out, then placed side by side
            layout = SugiyamaLayout(component)
            layout.xspace, layout.yspace = X_SPACE, Y_SPACE
            roots = [vertices[self.initial]] if vertices[self.initial] in component.sV else None
            layout.init_all(roots=roots)
            layout.draw()
            members = [v.view for v in component.sV]
            left = min(b.xy[0] - b.w / 2 for b in members)
            shift = offset - left
            for box in members:
                box.xy = (box.xy[0] + shift, box.xy[1])
            for edge in component.sE:
                edge.view.points = [(x + shift, y) for x, y in edge.view.points]
            offset = max(b.xy[0] + b.w / 2 for b in members) + 3 * PADDING
        self.boxes = boxes
        self.edges = [
            _EdgeDrawing(s, t, " · ".join(text), dashed[(s, t)], routes[(s, t)].points if s != t else [])
            for (s, t), text in labels.items()
        ]

    def svg(self, active: str | None = None, pending: str | None = None) -> str:
        """The graph as one ``<svg>`` element: ``active`` filled, the edge to ``pending`` orange."""
        xs = [b.xy[0] - b.w / 2 for b in self.boxes.values()] + [b.xy[0] + b.w / 2 + 40 for b in self.boxes.values()]
        ys = [b.xy[1] - b.h / 2 for b in self.boxes.values()] + [b.xy[1] + b.h / 2 for b in self.boxes.values()]
        for edge in self.edges:
            xs += [p[0] for p in edge.points]
            label_x = self._label_anchor(edge)[0] + 4 + (FONT - 2) * 0.6 * min(len(edge.label), LABEL_CHARS)
            xs.append(label_x)
        x0, y0 = min(xs) - PADDING - 40, min(ys) - PADDING - 24  # room for the initial arrow
        width, height = max(xs) - x0 + PADDING, max(ys) - y0 + PADDING
        parts = [f'<svg xmlns="http://www.w3.org/2000/svg" class="wbosc-state-graph" width="100%" '
                 f'viewBox="{x0:.0f} {y0:.0f} {width:.0f} {height:.0f}" font-family="sans-serif" font-size="{FONT}">',
                 "<defs>" + "".join(
                     f'<marker id="arrow-{name}" viewBox="0 0 10 10" refX="9" refY="5" '
                     'markerWidth="7" markerHeight="7" '
                     f'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>'
                     for name, colour in (("edge", EDGE_COLOUR), ("pending", PENDING_COLOUR))) + "</defs>"]
        for edge in self.edges:
            parts.append(self._edge(edge, pending is not None and edge.source == active and edge.target == pending))
        start = self.boxes[self.initial]
        sx, sy = start.xy[0], start.xy[1] - start.h / 2
        parts.append(f'<circle cx="{sx:.1f}" cy="{sy - 20:.1f}" r="4" fill="#212529"/>'
                     f'<line x1="{sx:.1f}" y1="{sy - 16:.1f}" x2="{sx:.1f}" y2="{sy:.1f}" stroke="#212529" '
                     'marker-end="url(#arrow-edge)"/>')
        for name, box in self.boxes.items():
            parts.append(self._node(name, box, name == active))
        parts.append("</svg>")
        return "".join(parts)

    def _node(self, name: str, box: _Box, active: bool) -> str:
        x, y = box.xy[0] - box.w / 2, box.xy[1] - box.h / 2
        fill, text, weight = (ACTIVE_FILL, ACTIVE_TEXT, "bold") if active else (NODE_FILL, "#212529", "normal")
        rect = (f'<rect x="{x:.1f}" y="{y:.1f}" width="{box.w:.1f}" height="{box.h:.1f}" rx="6" fill="{fill}" '
                f'stroke="{NODE_STROKE}"/>')
        if name in self.terminal:  # a terminal state: double border
            rect += (f'<rect x="{x - 3:.1f}" y="{y - 3:.1f}" width="{box.w + 6:.1f}" height="{box.h + 6:.1f}" rx="8" '
                     f'fill="none" stroke="{NODE_STROKE}"/>')
        state = " active" if active else ""
        return (f'<g class="state{state}" data-state="{html.escape(name)}">{rect}<text x="{box.xy[0]:.1f}" '
                f'y="{box.xy[1] + FONT / 3:.1f}" text-anchor="middle" fill="{text}" font-weight="{weight}">'
                f"{html.escape(name)}</text></g>")

    def _edge(self, edge: _EdgeDrawing, pending: bool) -> str:
        colour, marker = (PENDING_COLOUR, "pending") if pending else (EDGE_COLOUR, "edge")
        dash = ' stroke-dasharray="5,4"' if edge.dashed else ""
        title = f"<title>{html.escape(edge.source)} → {html.escape(edge.target)}: {html.escape(edge.label)}</title>"
        if edge.source == edge.target:
            box = self.boxes[edge.source]
            x, y = box.xy[0] + box.w / 2, box.xy[1]
            path = f"M{x:.1f},{y - 6:.1f} C{x + 34:.1f},{y - 22:.1f} {x + 34:.1f},{y + 22:.1f} {x:.1f},{y + 6:.1f}"
        else:
            path = "M" + " L".join(f"{px:.1f},{py:.1f}" for px, py in self._clipped(edge))
        label_at = self._label_anchor(edge)
        text = edge.label if len(edge.label) <= LABEL_CHARS else edge.label[: LABEL_CHARS - 1] + "…"
        return (f'<g class="transition">{title}<path d="{path}" fill="none" stroke="{colour}" stroke-width="1.5"{dash} '
                f'marker-end="url(#arrow-{marker})"/><text x="{label_at[0] + 4:.1f}" y="{label_at[1]:.1f}" '
                f'font-size="{FONT - 2}" fill="#495057">{html.escape(text)}</text></g>')

    def _label_anchor(self, edge: _EdgeDrawing) -> tuple[float, float]:
        if edge.source == edge.target:
            box = self.boxes[edge.source]
            return box.xy[0] + box.w / 2 + 30, box.xy[1]
        return _midpoint(self._clipped(edge))

    def _clipped(self, edge: _EdgeDrawing) -> list[tuple[float, float]]:
        """The route with its ends moved from the node centres to the node borders."""
        points = list(edge.points) or [self.boxes[edge.source].xy, self.boxes[edge.target].xy]
        points[0] = _border(self.boxes[edge.source], points[1])
        points[-1] = _border(self.boxes[edge.target], points[-2])
        return points


def _border(box: _Box, towards: Sequence[float]) -> tuple[float, float]:
    """Where the segment from the box centre to ``towards`` leaves the box."""
    cx, cy = box.xy
    dx, dy = towards[0] - cx, towards[1] - cy
    if dx == 0 and dy == 0:
        return cx, cy
    scale = min(box.w / 2 / abs(dx) if dx else math.inf, box.h / 2 / abs(dy) if dy else math.inf)
    return cx + dx * scale, cy + dy * scale


def _midpoint(points: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """The point halfway along a polyline."""
    lengths = [math.dist(a, b) for a, b in zip(points, points[1:])]
    remaining = sum(lengths) / 2
    for (a, b), length in zip(zip(points, points[1:]), lengths):
        if remaining <= length and length > 0:
            f = remaining / length
            return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        remaining -= length
    return points[-1]
