"""Figures of a run folder (``trace.npz`` + ``metrics.json``) as PNGs: shared helpers, and
``write_figures``, which asks the run's robot (named in its trace) for its figures."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cablesim.errors import ScenarioError  # noqa: E402
from cablesim.robots import load_robot  # noqa: E402

SIZE_IN = (10.0, 6.0)
DPI = 100  # -> 1000 x 600 px

__all__ = ["SIZE_IN", "finish", "plt", "save", "title", "write_figures"]


def load_run(run_dir: str | Path) -> tuple[dict, dict]:
    """The trace and metrics of a run folder; ScenarioError with one line on any bad input."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ScenarioError(f"{run_dir} is not a folder (give a run folder with trace.npz and metrics.json)")
    for name in ("trace.npz", "metrics.json"):
        if not (run_dir / name).is_file():
            raise ScenarioError(f"{run_dir} holds no run: {name} is missing")
    try:
        with np.load(run_dir / "trace.npz") as npz:
            trace = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        what = type(exc).__name__
        raise ScenarioError(f"{run_dir / 'trace.npz'} is not a readable trace ({what})") from None
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError(f"{run_dir / 'metrics.json'} is not valid JSON ({exc})") from None
    if "t" not in trace or not isinstance(metrics, dict):
        raise ScenarioError(f"{run_dir} does not hold a cablesim trace and metrics")
    return trace, metrics


def title(fig, metrics: dict, what: str) -> None:
    fig.suptitle(f"{what}: {metrics.get('scenario', '?')}, controller {metrics.get('controller', '?')}")


def save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def finish(fig, ax, metrics: dict, xlabel: str, ylabel: str, what: str, path: Path) -> Path:
    """Labels, grid, legend and title of a one-panel figure; save it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    title(fig, metrics, what)
    return save(fig, path)


def write_figures(
    run_dir: str | Path, out_dir: str | Path | None = None, figure_set: str | None = None
) -> list[Path]:
    """The robot's figures of a run folder, or its named ``figure_set``."""
    trace, metrics = load_run(run_dir)
    if trace["t"].size < 2:
        raise ScenarioError(f"{run_dir}: the trace has fewer than two ticks, nothing to plot")
    if "robot" not in trace:
        raise ScenarioError(f"{run_dir}: the trace names no robot")
    robot = load_robot(str(trace["robot"]))
    if figure_set is not None and figure_set not in robot.figure_sets:
        sets = ", ".join(robot.figure_sets) or "none"
        raise ScenarioError(f"the {robot.name} robot has no figure set {figure_set!r} (its sets: {sets})")
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    if figure_set is None:
        return robot.figures(trace, metrics, out)
    return robot.figure_set(figure_set, trace, metrics, out)
