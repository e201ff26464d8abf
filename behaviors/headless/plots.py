"""PNG plots of a recorded run, with the active state drawn as coloured bands behind each plot.

The curves are read from the run's ``log.csv`` (:func:`read_log`), not from memory: a long run is
read in buckets of rows, each giving its minimum and maximum, so at most
2 × :data:`MAX_POINTS` points are drawn per curve and a one-sample spike still shows.
"""

from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from wbosc.behaviors.headless.log_row import goal_components, is_text_column
from wbosc.behaviors.headless.recorder import Recorder

MAX_POINTS = 4000  # buckets per curve


def _float(text: str) -> float:
    return float(text) if text else math.nan


def read_log(path: Path, max_points: int = MAX_POINTS) -> dict[str, np.ndarray]:
    """The numeric columns of a ``log.csv`` by name, in order (text columns, see
    :func:`~wbosc.behaviors.headless.log_row.is_text_column`, are left out). Up to ``max_points`` rows are
    returned as they are; a longer log is cut into that many buckets of consecutive rows, each
    giving two points: its minimum at its first time and its maximum at its last."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = sum(1 for _ in handle) - 1
    bucket = max(1, math.ceil(rows / max_points))
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader, [])
        numeric = [i for i, name in enumerate(header) if not is_text_column(name)]
        points: list[np.ndarray] = []
        block: list[list[float]] = []
        for line in reader:
            block.append([_float(line[i]) for i in numeric])
            if len(block) == bucket:
                points.extend(_reduce(block))
                block = []
        if block:
            points.extend(_reduce(block))
    if not numeric:
        return {}
    values = np.array(points).reshape(-1, len(numeric))
    return {header[i]: values[:, k] for k, i in enumerate(numeric)}


def _reduce(block: list[list[float]]) -> list[np.ndarray]:
    """One row as it is, or a bucket's (first time, minima) and (last time, maxima)."""
    values = np.array(block)
    if len(block) == 1:
        return [values[0]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a column empty in the whole bucket
        low, high = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
    low[0], high[0] = values[0, 0], values[-1, 0]  # column 0 is the time
    return [low, high]


def _series(log: dict[str, np.ndarray], key: str) -> np.ndarray:
    return log.get(key, np.full(len(log["time"]), np.nan))


def _state_bands(ax: plt.Axes, intervals: list[dict[str, Any]], label: bool) -> None:
    colours = plt.get_cmap("tab20").colors  # type: ignore[attr-defined]  # tab20 is a ListedColormap
    names = list(dict.fromkeys(str(i["name"]) for i in intervals))
    for interval in intervals:
        colour = colours[names.index(str(interval["name"])) % len(colours)]
        ax.axvspan(float(interval["t_enter"]), float(interval["t_exit"]), color=colour, alpha=0.18, lw=0)
        if label:
            ax.text(float(interval["t_enter"]), 1.0, f" {interval['name']}", transform=ax.get_xaxis_transform(),
                    fontsize=7, va="top", rotation=90, alpha=0.8)


def _figure(recorder: Recorder, rows: int, title: str) -> tuple[plt.Figure, list[plt.Axes]]:
    return state_figure(recorder.state_intervals(), rows, title)


#: A time plot's width and each row's height (inches), and the margins around the stack of rows
#: (inches: room for the y tick labels and label, the title, the x tick labels and label).
FIGURE_WIDTH, ROW_HEIGHT = 10.0, 3.2
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_TOP, MARGIN_BOTTOM, ROW_GAP = 0.85, 0.15, 0.35, 0.5, 0.25


def state_figure(intervals: list[dict[str, object]], rows: int, title: str) -> tuple[plt.Figure, list[plt.Axes]]:
    """``rows`` stacked time plots sharing the x axis, the states (``Recorder.state_intervals``)
    drawn as coloured bands behind each; save it with :func:`save_figure`.

    The margins are fixed (in inches, whatever the number of rows) rather than measured from the
    drawn text at saving (``tight_layout``): measuring draws every tick label once more, which cost
    a third of the time a run's plots took."""
    height = ROW_HEIGHT * rows
    axes_height = (height - MARGIN_TOP - MARGIN_BOTTOM - (rows - 1) * ROW_GAP) / rows
    spacing = {"left": MARGIN_LEFT / FIGURE_WIDTH, "right": 1.0 - MARGIN_RIGHT / FIGURE_WIDTH,
               "top": 1.0 - MARGIN_TOP / height, "bottom": MARGIN_BOTTOM / height,
               "hspace": ROW_GAP / axes_height}  # matplotlib's gap: a fraction of an axes' height
    fig, grid = plt.subplots(rows, 1, figsize=(FIGURE_WIDTH, height), sharex=True, squeeze=False,
                             gridspec_kw=spacing)
    axes = list(grid[:, 0])
    for i, ax in enumerate(axes):
        _state_bands(ax, intervals, label=i == 0)
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    return fig, axes


def _legend(ax: Axes, **options: object) -> None:
    """A legend when the axes have labelled lines (a run that faulted at once logged no contact
    estimates: an empty legend only warns)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**options)


def write_plots(recorder: Recorder, directory: Path) -> list[Path]:
    """errors.png, goals.png, com.png, contacts.png, torques.png and, when the run had internal
    forces, internal_forces.png, from ``directory/log.csv``; returns the written paths."""
    log = read_log(directory / "log.csv")
    if "time" not in log or not len(log["time"]):
        return []
    columns = list(log)
    time = log["time"]
    written = []

    fig, (ax,) = _figure(recorder, 1, f"{recorder.runner.skill.name}: task errors")
    for key in (c for c in columns if c.startswith("err:")):
        ax.semilogy(time, np.maximum(_series(log, key), 1e-9), label=key[4:], lw=1)
    ax.set_ylabel("error norm")
    _legend(ax, fontsize=7, ncol=4)
    written.append(save_figure(fig, directory / "errors.png"))

    tasks = [c[4:] for c in columns if c.startswith("err:") and goal_components(columns, c[4:])]
    if tasks:
        written.append(_goals(recorder, log, tasks, directory / "goals.png"))

    fig, axes = _figure(recorder, 3, "centre of mass (world)")
    for ax, axis in zip(axes, "xyz"):
        ax.plot(time, _series(log, f"com_{axis}"), lw=1)
        ax.set_ylabel(f"CoM {axis} (m)")
    written.append(save_figure(fig, directory / "com.png"))

    fig, (ax_force, ax_cop) = _figure(recorder, 2, "contacts: normal forces and CoPs")
    for key in (c for c in columns if c.startswith("fn:")):
        name = key[3:]
        ax_force.plot(time, _series(log, key), label=name, lw=1)
        ax_cop.plot(time, _series(log, f"cop_x:{name}"), label=f"{name} x", lw=1)
        ax_cop.plot(time, _series(log, f"cop_y:{name}"), label=f"{name} y", lw=1, ls="--")
    ax_force.set_ylabel("normal force (N)")
    ax_cop.set_ylabel("CoP (m, world)")
    _legend(ax_force, fontsize=7)
    _legend(ax_cop, fontsize=7, ncol=2)
    written.append(save_figure(fig, directory / "contacts.png"))

    labels = [c[len("fint_ref:"):] for c in columns if c.startswith("fint_ref:")]
    if labels:
        written.append(_internal_forces(recorder, log, labels, directory / "internal_forces.png"))

    fig, (ax,) = _figure(recorder, 1, "joint torques")
    for key in (c for c in columns if c.startswith("tau:")):
        ax.plot(time, _series(log, key), lw=0.7)
    ax.set_ylabel("torque (N m)")
    written.append(save_figure(fig, directory / "torques.png"))
    return written


def _goals(recorder: Recorder, log: dict[str, np.ndarray], tasks: list[str], path: Path) -> Path:
    """One plot per task with a goal: each goal component (dashed) against the actual value
    (solid, same colour), as ``log.csv`` has them."""
    time, columns = log["time"], list(log)
    colours = plt.get_cmap("tab10").colors  # type: ignore[attr-defined]  # tab10 is a ListedColormap
    fig, axes = _figure(recorder, len(tasks), "goals (dashed) and actual values (solid)")
    for ax, task in zip(axes, tasks):
        components = goal_components(columns, task)
        for index, component in enumerate(components):
            colour = colours[index % len(colours)]
            ax.plot(time, _series(log, f"actual_{component}:{task}"), color=colour, lw=1,
                    label=component if len(components) <= 12 else None)
            ax.plot(time, _series(log, f"goal_{component}:{task}"), color=colour, lw=1, ls="--")
        ax.set_ylabel(task)
        _legend(ax, fontsize=6, ncol=6, loc="upper right")
    return save_figure(fig, path)


def _internal_forces(recorder: Recorder, log: dict[str, np.ndarray], labels: list[str], path: Path) -> Path:
    """Tensions (reference solid, sensed dashed, model dotted), the surface moments sensed, and the
    tracking error (sensed - reference) of every coordinate."""
    time = log["time"]
    fig, (ax_t, ax_m, ax_e) = _figure(recorder, 3, "internal forces: reference, model estimate, sensed (MuJoCo)")
    colours = plt.get_cmap("tab10").colors  # type: ignore[attr-defined]  # tab10 is a ListedColormap
    tensions = [label for label in labels if label.startswith("tension:")]
    for index, label in enumerate(tensions):
        colour = colours[index % len(colours)]
        ax_t.plot(time, _series(log, f"fint_ref:{label}"), color=colour, lw=1.2, label=label[len("tension:"):])
        ax_t.plot(time, _series(log, f"fint_sensed:{label}"), color=colour, lw=0.8, ls="--")
        ax_t.plot(time, _series(log, f"fint_model:{label}"), color=colour, lw=0.8, ls=":")
    for label in labels:
        if not label.startswith("tension:"):
            ax_m.plot(time, _series(log, f"fint_sensed:{label}"), lw=0.7, label=label)
        ax_e.plot(time, _series(log, f"fint_sensed:{label}") - _series(log, f"fint_ref:{label}"), lw=0.7, label=label)
    ax_t.set_ylabel("tension (N)")
    ax_m.set_ylabel("sensed moments (N m)")
    ax_e.set_ylabel("sensed - reference")
    _legend(ax_t, fontsize=6, ncol=3, title="solid: reference, dashed: sensed, dotted: model", title_fontsize=6)
    _legend(ax_m, fontsize=5, ncol=4)
    return save_figure(fig, path)


def save_figure(fig: plt.Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` and free it; its layout is its builder's (the time plots'
    margins are :func:`state_figure`'s)."""
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
