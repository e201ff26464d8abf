"""Margin maps of a sweep: pass/fail, and a chosen figure, over two swept parameters (PNG).

A parameter given as a grid is an axis of categories (its values in order, numbers or names); the
cells of the map are the grid's points, each showing the share of its cases that passed (1 where
every case at that point passed: other parameters, or random draws, may vary within a cell) and
the figure's worst value over them, written in the cell. A drawn (random) parameter has no grid:
its cases are points, coloured likewise. Where the colours change is the margin: the largest push
that still passes, the table motion where the tension tracking breaks. A figure's colours are on a log
scale where its values span more than two decades (:func:`figure_norm`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colors

from wbosc.behaviors.format.sweeps import MarginMap, SweepSpec
from wbosc.behaviors.headless.plots import plt, save_figure
from wbosc.behaviors.tools.sweep.table import worst_first


def default_maps(sweep: SweepSpec) -> list[MarginMap]:
    """The sweep's own maps, or pass/fail over its first two varying parameters (none with fewer)."""
    if sweep.maps:
        return list(sweep.maps)
    varying = sweep.parameters
    if len(varying) < 2:
        return []
    return [MarginMap(varying[0], varying[1], None, sweep.span)]  # type: ignore[arg-type]  # a sweep read from a file has a span


def map_name(margin_map: MarginMap) -> str:
    figure = f"-{margin_map.figure}" if margin_map.figure else ""
    return f"map-{margin_map.x}-{margin_map.y}{figure}.png".replace(":", "_")


def draw_map(margin_map: MarginMap, rows: Sequence[dict], grid: dict[str, tuple], path: Path, title: str) -> Path:
    """One margin map of ``rows`` (the sweep table's) into ``path``."""
    x, y, figure = (f"param:{margin_map.x}", f"param:{margin_map.y}",
                    margin_map.figure)
    panels = 2 if figure else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.5 * panels, 4.5), squeeze=False)
    if margin_map.x in grid and margin_map.y in grid:
        _grid_panels(axes[0], rows, x, y, figure, [_cell(v) for v in grid[margin_map.x]],
                     [_cell(v) for v in grid[margin_map.y]])
    else:
        _point_panels(axes[0], rows, x, y, figure)
    for ax in axes[0]:
        ax.set_xlabel(margin_map.x)
        ax.set_ylabel(margin_map.y)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()  # colour bars and panel titles of any length: measured
    return save_figure(fig, path)


def _cell(value: object) -> object:
    """A grid value as the table has it (vectors as text)."""
    if isinstance(value, (list, tuple)):
        return "[" + " ".join(f"{v:g}" for v in value) + "]"
    return value


def _label(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _grid_panels(axes: Sequence, rows: Sequence[dict], x: str, y: str, figure: str | None,
                 xs: list, ys: list) -> None:
    share = np.full((len(ys), len(xs)), np.nan)
    worst = np.full((len(ys), len(xs)), np.nan)
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            cell = [row for row in rows if row.get(x) == xv and row.get(y) == yv]
            if not cell:
                continue
            share[j, i] = np.mean([bool(row["passed"]) for row in cell])
            values = [row[figure] for row in cell if figure and _number(row.get(figure))]
            if values:
                worst[j, i] = min(values) if worst_first(figure or "") else max(values)
    image = axes[0].imshow(share, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    axes[0].figure.colorbar(image, ax=axes[0], label="share of cases passed")
    axes[0].set_title("pass / fail", fontsize=9)
    panels = [(axes[0], share, "{:.0%}")]
    if figure:
        image = axes[1].imshow(worst, origin="lower", cmap="viridis_r" if not worst_first(figure) else "viridis",
                               aspect="auto", norm=figure_norm(worst))
        axes[1].figure.colorbar(image, ax=axes[1], label=_short(figure))
        axes[1].set_title(f"{figure} ({'lowest' if worst_first(figure) else 'highest'} per cell)", fontsize=9)
        panels.append((axes[1], worst, "{:.3g}"))
    for ax, grid, text in panels:
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs], rotation=45 if len(xs) > 6 else 0, fontsize=7)
        ax.set_yticks(range(len(ys)), [_label(v) for v in ys], fontsize=7)
        for (j, i), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(i, j, text.format(value), ha="center", va="center", fontsize=6)


def _point_panels(axes: Sequence, rows: Sequence[dict], x: str, y: str, figure: str | None) -> None:
    usable = [row for row in rows if _number(row.get(x)) and _number(row.get(y))]
    xs = np.array([row[x] for row in usable], dtype=float)
    ys = np.array([row[y] for row in usable], dtype=float)
    passed = np.array([bool(row["passed"]) for row in usable])
    axes[0].scatter(xs[passed], ys[passed], c="tab:green", s=18, label="passed")
    axes[0].scatter(xs[~passed], ys[~passed], c="tab:red", marker="x", s=24, label="failed")
    axes[0].legend(fontsize=7)
    axes[0].set_title("pass / fail", fontsize=9)
    if figure:
        values = np.array([row.get(figure) if _number(row.get(figure)) else np.nan for row in usable], dtype=float)
        points = axes[1].scatter(xs, ys, c=values, cmap="viridis", s=20, norm=figure_norm(values))
        axes[1].figure.colorbar(points, ax=axes[1], label=_short(figure))
        axes[1].set_title(figure, fontsize=9)


def figure_norm(values: np.ndarray) -> colors.Normalize:
    """The colour scale of a figure's values: linear, or logarithmic where they span more than
    two decades (a case that fell, its error a thousand times the others', would otherwise paint
    every other cell one colour): log for positive values, symmetric log when some are not."""
    finite = values[np.isfinite(values)]
    if finite.size < 2:
        return colors.Normalize()
    magnitude = np.abs(finite)
    small, large = float(np.min(magnitude[magnitude > 0], initial=np.inf)), float(np.max(magnitude))
    if not large > 100.0 * small:
        return colors.Normalize()
    if finite.min() > 0:
        return colors.LogNorm(vmin=float(finite.min()), vmax=float(finite.max()))
    return colors.SymLogNorm(linthresh=max(float(np.median(magnitude)), 1e-3 * large), vmin=float(finite.min()),
                             vmax=float(finite.max()))


def _short(figure: str) -> str:
    """A figure's last name for a colour bar (the panel's title gives it whole)."""
    return figure.rsplit(".", 1)[-1]


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
