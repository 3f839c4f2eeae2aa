"""Figures of a brachiation run, the counterparts of paper 001's Figs. 3-9: joint angles, the
free hand's path in the plane with the line, joint velocities, shoulder torque, the NMPC
objective."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablesim.figures import SIZE_IN, finish, plt
from cablesim.robots.brachiation.metrics import grasp_events
from cablesim.sinks.trace import events_from_trace


def _mark_grasps(ax, trace) -> None:
    for i, tg in enumerate(e["t"] for e in grasp_events(events_from_trace(trace))):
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
        _mark_grasps(ax, trace)
        paths.append(finish(fig, ax, metrics, "time (s)", ylabel, what, out / name))

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    free = np.where(trace["fixed_hand"] == 1, trace["hand_2"], trace["hand_1"])
    line_z = float(trace["const_line_height"])
    ax.axhline(line_z, color="k", lw=2.0, label="line")
    fixed = trace["fixed_hand"][:, 0]
    breaks = np.flatnonzero(np.diff(fixed)) + 1  # a switch: the free hand is the other one
    for k, seg in enumerate(np.split(np.arange(len(t)), breaks)):
        ax.plot(free[seg, 0], free[seg, 1], lw=1.2, color="C0", label="free hand" if k == 0 else None)
    grasps = grasp_events(events_from_trace(trace))
    if grasps:
        ax.plot([e["x"] for e in grasps], [e["z"] for e in grasps], "rv", label="grasps")
    if np.ptp(free[:, 0]) < 3.0:  # a short path: true proportions
        ax.set_aspect("equal", adjustable="datalim")
    else:  # a long traverse: the height range only
        ax.set_ylim(min(float(free[:, 1].min()), line_z) - 0.1, max(float(free[:, 1].max()), line_z) + 0.1)
    paths.append(
        finish(
            fig,
            ax,
            metrics,
            "x along the line (m)",
            "height z (m)",
            "Free hand in the plane (paper 001 Figs. 4, 8)",
            out / "hand_path.png",
        )
    )

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    ax.plot(t, trace["ctrl"][:, 0], lw=1.3, label="applied")
    limit = float(trace["const_torque_limit"])
    if limit:
        ax.axhline(limit, color="k", lw=0.8, ls="--", label="bounds")
        ax.axhline(-limit, color="k", lw=0.8, ls="--")
    _mark_grasps(ax, trace)
    paths.append(
        finish(fig, ax, metrics, "time (s)", "shoulder torque (N m)", "Control input", out / "torque.png")
    )

    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    cost = trace["cost"].astype(float)
    ax.plot(t, cost, lw=1.3, label="objective")
    _mark_grasps(ax, trace)
    if np.all(cost[np.isfinite(cost)] > 0):
        ax.set_yscale("log")
    paths.append(
        finish(
            fig,
            ax,
            metrics,
            "time (s)",
            "optimal cost",
            "NMPC objective (paper 001 Figs. 7, 9)",
            out / "objective.png",
        )
    )
    return paths


PAPER_FIGURES = {  # what each of paper 001's figures shows, by the simulation it belongs to
    "angles": (3, "Angular position of the joints"),
    "path": (4, "Position of the end effector on plan XY"),
    "rates": (5, "Angular velocity of the joints"),
    "torque": (6, "Torque applied on joint 2"),
    "objective": (7, "Objective function"),
}
SIM2_FIGURES = {
    "path": (8, "Position of the end effector on plan XY"),
    "objective": (9, "Objective function"),
}


def _paper_axes(name: str, metrics: dict):
    number, caption = (
        SIM2_FIGURES
        if metrics.get("scenario") == "brachiation-sim2" and name in SIM2_FIGURES
        else PAPER_FIGURES
    )[name]
    fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
    return fig, ax, number, caption


def _save_paper(fig, ax, metrics, xlabel, ylabel, number, caption, out: Path, name: str) -> Path:
    what = f"Paper 001 Fig. {number} ({caption})"
    return finish(fig, ax, metrics, xlabel, ylabel, what, out / f"paper_fig{number}_{name}.png")


def paper_figures(trace: dict, metrics: dict, out: Path) -> list[Path]:
    """Paper 001's Figs. 3-7 for a run (Figs. 8 and 9 in place of 4 and 7 for sim 2): the
    paper's joint coordinates of the fixed hand's chain (discontinuous at a switch, as in the
    paper), the free hand in the plane relative to the first fixed hand with the line at y = 0,
    the shoulder torque and the NMPC objective, each switch marked."""
    t = trace["t"]
    paths = []
    for key, name, ylabel in (("theta", "angles", "angle (rad)"), ("theta_dot", "rates", "rate (rad/s)")):
        fig, ax, number, caption = _paper_axes(name, metrics)
        for i in range(3):
            ax.plot(t, trace[key][:, i], lw=1.3, label=f"theta {i + 1}")
        _mark_grasps(ax, trace)
        paths.append(_save_paper(fig, ax, metrics, "time (s)", ylabel, number, caption, out, name))

    fig, ax, number, caption = _paper_axes("path", metrics)
    origin = np.array([trace["hand_1"][0, 0], float(trace["const_line_height"])])
    free = np.where(trace["fixed_hand"] == 1, trace["hand_2"], trace["hand_1"]) - origin
    ax.axhline(0.0, color="k", lw=2.0, label="line (y = 0)")
    breaks = np.flatnonzero(np.diff(trace["fixed_hand"][:, 0])) + 1
    for k, seg in enumerate(np.split(np.arange(len(t)), breaks)):
        ax.plot(free[seg, 0], free[seg, 1], lw=1.2, color="C0", label="end effector" if k == 0 else None)
    grasps = grasp_events(events_from_trace(trace))
    if grasps:
        ax.plot(
            [e["x"] - origin[0] for e in grasps], [e["z"] - origin[1] for e in grasps], "rv", label="switch"
        )
    ax.set_aspect("equal", adjustable="datalim")
    paths.append(_save_paper(fig, ax, metrics, "x (m)", "y (m)", number, caption, out, "path"))

    fig, ax, number, caption = _paper_axes("torque", metrics)
    ax.plot(t, trace["ctrl"][:, 0], lw=1.3, drawstyle="steps-post", label="u (joint 2)")
    _mark_grasps(ax, trace)
    paths.append(_save_paper(fig, ax, metrics, "time (s)", "torque (N m)", number, caption, out, "torque"))

    fig, ax, number, caption = _paper_axes("objective", metrics)
    ax.plot(t, trace["cost"].astype(float), lw=1.3, marker=".", label="optimal cost Phi*")
    _mark_grasps(ax, trace)
    paths.append(_save_paper(fig, ax, metrics, "time (s)", "objective", number, caption, out, "objective"))
    return paths
