"""PNG plots of a recorded run, with the active state drawn as coloured bands behind each plot."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wbosc.behaviors.recorder import Recorder  # noqa: E402


def _series(recorder: Recorder, key: str) -> np.ndarray:
    return np.array([row.get(key, np.nan) for row in recorder.rows], dtype=float)


def _state_bands(ax: plt.Axes, intervals: list[dict[str, object]], label: bool) -> None:
    colours = plt.get_cmap("tab20").colors
    names = list(dict.fromkeys(str(i["name"]) for i in intervals))
    for interval in intervals:
        colour = colours[names.index(str(interval["name"])) % len(colours)]
        ax.axvspan(float(interval["t_enter"]), float(interval["t_exit"]), color=colour, alpha=0.18, lw=0)
        if label:
            ax.text(float(interval["t_enter"]), 1.0, f" {interval['name']}", transform=ax.get_xaxis_transform(),
                    fontsize=7, va="top", rotation=90, alpha=0.8)


def _figure(recorder: Recorder, rows: int, title: str) -> tuple[plt.Figure, list[plt.Axes]]:
    return state_figure(recorder.state_intervals(), rows, title)


def state_figure(intervals: list[dict[str, object]], rows: int, title: str) -> tuple[plt.Figure, list[plt.Axes]]:
    """``rows`` stacked time plots sharing the x axis, the states (``Recorder.state_intervals``)
    drawn as coloured bands behind each; save it with :func:`save_figure`."""
    fig, axes = plt.subplots(rows, 1, figsize=(10, 3.2 * rows), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    for i, ax in enumerate(axes):
        _state_bands(ax, intervals, label=i == 0)
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    return fig, axes


def write_plots(recorder: Recorder, directory: Path) -> list[Path]:
    """errors.png, com.png, contacts.png, torques.png; returns the written paths."""
    if not recorder.rows:
        return []
    columns = recorder.columns()
    time = _series(recorder, "time")
    written = []

    fig, (ax,) = _figure(recorder, 1, f"{recorder.runner.skill.name}: task errors")
    for key in (c for c in columns if c.startswith("err:")):
        ax.semilogy(time, np.maximum(_series(recorder, key), 1e-9), label=key[4:], lw=1)
    ax.set_ylabel("error norm")
    ax.legend(fontsize=7, ncol=4)
    written.append(save_figure(fig, directory / "errors.png"))

    fig, axes = _figure(recorder, 3, "centre of mass (world)")
    for ax, axis in zip(axes, "xyz"):
        ax.plot(time, _series(recorder, f"com_{axis}"), lw=1)
        ax.set_ylabel(f"CoM {axis} (m)")
    written.append(save_figure(fig, directory / "com.png"))

    fig, (ax_force, ax_cop) = _figure(recorder, 2, "contacts: normal forces and CoPs")
    for key in (c for c in columns if c.startswith("fn:")):
        name = key[3:]
        ax_force.plot(time, _series(recorder, key), label=name, lw=1)
        ax_cop.plot(time, _series(recorder, f"cop_x:{name}"), label=f"{name} x", lw=1)
        ax_cop.plot(time, _series(recorder, f"cop_y:{name}"), label=f"{name} y", lw=1, ls="--")
    ax_force.set_ylabel("normal force (N)")
    ax_cop.set_ylabel("CoP (m, world)")
    ax_force.legend(fontsize=7)
    ax_cop.legend(fontsize=7, ncol=2)
    written.append(save_figure(fig, directory / "contacts.png"))

    fig, (ax,) = _figure(recorder, 1, "joint torques")
    for key in (c for c in columns if c.startswith("tau:")):
        ax.plot(time, _series(recorder, key), lw=0.7)
    ax.set_ylabel("torque (N m)")
    written.append(save_figure(fig, directory / "torques.png"))
    return written


def save_figure(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
