"""Figures of a run (``trace.npz`` + ``metrics.json``) as PNGs, the counterparts of the papers':

* cable robot (paper 000): Fig. 4, desired vs actual position and orientation (six panels);
  Fig. 5, the six cable tensions with their bounds.
* brachiation robot (paper 001): Figs. 3-9, joint angles, the free hand's path in the plane
  with the line, joint velocities, shoulder torque, and the NMPC objective.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cablesim.errors import ScenarioError  # noqa: E402

SIZE_IN = (10.0, 6.0)
DPI = 100  # -> 1000 x 600 px


def load_run(run_dir: str | Path) -> tuple[dict, dict]:
    run_dir = Path(run_dir)
    try:
        trace = dict(np.load(run_dir / "trace.npz"))
        metrics = json.loads((run_dir / "metrics.json").read_text())
    except FileNotFoundError as exc:
        raise ScenarioError(f"{run_dir} holds no run (trace.npz and metrics.json): {exc}") from None
    return trace, metrics


def _title(fig, metrics: dict, what: str) -> None:
    fig.suptitle(f"{what}: {metrics.get('scenario', '?')}, controller {metrics.get('controller', '?')}")


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _finish(fig, ax, metrics: dict, xlabel: str, ylabel: str, what: str, path: Path) -> Path:
    """Labels, grid, legend and title of a one-panel figure; save it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    _title(fig, metrics, what)
    return _save(fig, path)


def _grasp_times(metrics: dict) -> list[float]:
    return [e["t"] for e in metrics.get("events", []) if e["kind"] == "grasp" and e["t"] > 0]


def cable_figures(trace: dict, metrics: dict, out: Path) -> list[Path]:
    t = trace["t"]
    pose, ref = trace["pose"], trace["pose_ref"]
    labels = [("x", "m"), ("y", "m"), ("z", "m"), ("roll", "rad"), ("pitch", "rad"), ("yaw", "rad")]
    fig, axes = plt.subplots(2, 3, figsize=SIZE_IN, sharex=True, constrained_layout=True)
    for i, ax in enumerate(axes.ravel()):
        name, unit = labels[i]
        ax.plot(t, ref[:, i], "k--", lw=1.2, label="desired")
        ax.plot(t, pose[:, i], lw=1.4, label="actual")
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(alpha=0.3)
        if i >= 3:
            ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="best")
    _title(fig, metrics, "Platform pose (paper 000 Fig. 4)")
    paths = [_save(fig, out / "fig4_pose.png")]

    tension = trace["tension"]
    umax = metrics.get("umax_N", float(np.max(tension)))
    fig, axes = plt.subplots(2, 3, figsize=SIZE_IN, sharex=True, sharey=True,
                             constrained_layout=True)
    for i, ax in enumerate(axes.ravel()):
        ax.plot(t, tension[:, i], lw=1.4, label="applied")
        ax.plot(t, trace["command"][:, i], ":", lw=1.0, label="requested")
        ax.axhline(0.0, color="k", lw=0.8, ls="--", label="bounds")
        ax.axhline(umax, color="k", lw=0.8, ls="--")
        ax.set_title(f"cable {i + 1}")
        ax.set_ylabel("tension (N)")
        ax.grid(alpha=0.3)
        if i >= 3:
            ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="best")
    _title(fig, metrics, "Cable tensions (paper 000 Fig. 5)")
    paths.append(_save(fig, out / "fig5_tensions.png"))
    return paths


def _mark_grasps(ax, metrics: dict) -> None:
    for i, tg in enumerate(_grasp_times(metrics)):
        ax.axvline(tg, color="grey", lw=0.8, ls=":", label="grasp" if i == 0 else None)


def brachiation_figures(trace: dict, metrics: dict, out: Path) -> list[Path]:
    t = trace["t"]
    paths = []
    for key, ylabel, what, name in (
        ("theta", "angle (rad)", "Joint angles (paper 001 Figs. 3, 6)", "joint_angles.png"),
        ("theta_dot", "rate (rad/s)", "Joint velocities (paper 001 Fig. 5)", "joint_velocities.png"),
    ):
        fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
        for i in range(3):
            ax.plot(t, trace[key][:, i], lw=1.3, label=f"theta {i + 1}")
        _mark_grasps(ax, metrics)
        paths.append(_finish(fig, ax, metrics, "time (s)", ylabel, what, out / name))

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    free = np.where(trace["fixed_hand"] == 1, trace["hand_2"], trace["hand_1"])
    line_z = float(np.median(trace["target"][:, 1]))
    ax.axhline(line_z, color="k", lw=2.0, label="line")
    fixed = trace["fixed_hand"][:, 0]
    breaks = np.flatnonzero(np.diff(fixed)) + 1  # a switch: the free hand is the other one
    for k, seg in enumerate(np.split(np.arange(len(t)), breaks)):
        ax.plot(free[seg, 0], free[seg, 1], lw=1.2, color="C0", label="free hand" if k == 0 else None)
    grasps = [e for e in metrics.get("events", []) if e["kind"] == "grasp" and e["t"] > 0]
    if grasps:
        ax.plot([e["x"] for e in grasps], [e["z"] for e in grasps], "rv", label="grasps")
    if np.ptp(free[:, 0]) < 3.0:  # a short path: true proportions
        ax.set_aspect("equal", adjustable="datalim")
    else:  # a long traverse: the height range only
        ax.set_ylim(min(float(free[:, 1].min()), line_z) - 0.1,
                    max(float(free[:, 1].max()), line_z) + 0.1)
    paths.append(_finish(fig, ax, metrics, "x along the line (m)", "height z (m)",
                         "Free hand in the plane (paper 001 Figs. 4, 8)", out / "hand_path.png"))

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    ax.plot(t, trace["ctrl"][:, 0], lw=1.3, label="applied")
    limit = metrics.get("torque_limit_Nm")
    if limit:
        ax.axhline(limit, color="k", lw=0.8, ls="--", label="bounds")
        ax.axhline(-limit, color="k", lw=0.8, ls="--")
    _mark_grasps(ax, metrics)
    paths.append(_finish(fig, ax, metrics, "time (s)", "shoulder torque (N m)", "Control input",
                         out / "torque.png"))

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    cost = trace["cost"].astype(float)
    ax.plot(t, cost, lw=1.3, label="objective")
    _mark_grasps(ax, metrics)
    if np.all(cost[np.isfinite(cost)] > 0):
        ax.set_yscale("log")
    paths.append(_finish(fig, ax, metrics, "time (s)", "optimal cost",
                         "NMPC objective (paper 001 Figs. 7, 9)", out / "objective.png"))
    return paths


def write_figures(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    trace, metrics = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    if trace["t"].size < 2:
        raise ScenarioError(f"{run_dir}: the trace has fewer than two ticks, nothing to plot")
    if "pose" in trace:
        return cable_figures(trace, metrics, out)
    if "theta" in trace:
        return brachiation_figures(trace, metrics, out)
    raise ScenarioError(f"{run_dir}: the trace is of no known robot")
