"""The cable robot's wrench-feasible workspace (``cablesim workspace``): where, at a fixed
orientation, tensions in [0, umax] hold the platform against gravity plus an extra wrench;
and whether the scenario's reference stays inside it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import SettingsError
from cablesim.robots.cable.dynamics import CableRobotParameters
from cablesim.robots.cable.kinematics import PITCH_LIMIT
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.reference_check import frame_box, sample_times, static_margins, structure_batch
from cablesim.robots.cable.wrench_workspace import (
    Workspace,
    wrench_feasible_workspace,
)
from cablesim.rotations import rotation_from_euler

MAX_RESOLUTION = 200


def check_orientation(orientation) -> np.ndarray:
    eta = np.asarray(orientation, dtype=float)
    if eta.shape != (3,) or not np.all(np.isfinite(eta)):
        raise SettingsError("--orientation needs three finite angles roll,pitch,yaw (rad)")
    if np.any(np.abs(eta[[0, 2]]) > math.pi):
        raise SettingsError(f"--orientation: roll and yaw must lie in [-pi, pi], got {eta[0]:g}, {eta[2]:g}")
    if abs(eta[1]) > PITCH_LIMIT:
        raise SettingsError(
            f"--orientation: pitch {eta[1]:g} rad is outside [-{PITCH_LIMIT}, {PITCH_LIMIT}] "
            "(Z-Y-X angles are singular at +-pi/2)"
        )
    return eta


def check_wrench(wrench) -> np.ndarray:
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise SettingsError("--wrench needs six finite numbers fx,fy,fz,mx,my,mz (N, N m)")
    return w


def required_wrench(params: CableRobotParameters, extra: np.ndarray) -> np.ndarray:
    """What the cables must supply at rest: ``-(m g + w_ext)``."""
    return -(np.concatenate([params.mass * params.gravity, np.zeros(3)]) + extra)


def compute(model: mujoco.MjModel, orientation, wrench, resolution: int) -> tuple[Workspace, dict]:
    if resolution > MAX_RESOLUTION:  # below 2: cell_axes refuses it
        raise SettingsError(f"--resolution must be at most {MAX_RESOLUTION}, got {resolution}")
    params = CableRobotParameters.from_model(model)
    eta = check_orientation(orientation)
    w = required_wrench(params, check_wrench(wrench))
    low, high = frame_box(params)
    ws = wrench_feasible_workspace(
        structure_batch(params, rotation_from_euler(eta)),
        w,
        params.tension_min,
        params.tension_max,
        low,
        high,
        resolution,
    )
    return ws, {
        "orientation_rad": eta.tolist(),
        "cable_wrench": w.tolist(),
        "low": low.tolist(),
        "high": high.tolist(),
    }


def reference_check(model: mujoco.MjModel, task, duration: float, wrench) -> dict:
    """Static feasibility along the reference, each pose at its own orientation."""
    params = CableRobotParameters.from_model(model)
    w = required_wrench(params, check_wrench(wrench))
    t = sample_times(duration)
    poses, _, _ = make_reference(task, model).sample(t)
    margin = static_margins(params, poses, w)
    outside = margin < 0
    intervals = []
    start = None
    for i, out in enumerate(outside):
        if out and start is None:
            start = i
        if start is not None and (not out or i == t.size - 1):
            end = i if out else i - 1
            intervals.append([float(t[start]), float(t[end])])
            start = None
    return {
        "inside": not bool(outside.any()),
        "samples": int(t.size),
        "fraction_inside": float(1 - outside.mean()),
        "min_margin_N": float(margin.min()),
        "min_margin_t_s": float(t[int(np.argmin(margin))]),
        "first_exit_t_s": float(t[int(np.argmax(outside))]) if outside.any() else None,
        "outside_intervals_s": intervals,
    }


def write(out: Path, ws: Workspace, meta: dict, reference: dict, resolution: int) -> dict:
    """workspace.json: grid, feasible mask, volume, margins, the reference check."""
    summary = {
        "resolution": resolution,
        "volume_m3": ws.volume,
        "feasible_cells": int(ws.feasible.sum()),
        "cells": int(ws.feasible.size),
        "cell_volume_m3": ws.cell_volume,
        **meta,
        "reference": reference,
    }
    margin = np.where(np.isfinite(ws.margin), ws.margin.astype(object), np.array(None))
    doc = dict(
        summary,
        axes_m={"x": ws.axes[0].tolist(), "y": ws.axes[1].tolist(), "z": ws.axes[2].tolist()},
        feasible=ws.feasible.astype(int).tolist(),
        margin_N=margin.tolist(),
    )
    (out / "workspace.json").write_text(json.dumps(doc, allow_nan=False))
    return summary


def figures(
    out: Path, ws: Workspace, reference_path: np.ndarray, title: str = "Wrench-feasible workspace"
) -> list[Path]:
    """Three orthogonal slices of the tension margin through the reference's mean position,
    the feasible boundary drawn, the reference projected; and a 3-D view of the feasible cells."""
    from cablesim.figures import plt, save

    centre = reference_path.mean(axis=0)
    index = [int(np.argmin(np.abs(ws.axes[i] - centre[i]))) for i in range(3)]
    names = "xyz"
    margin = np.where(np.isfinite(ws.margin), ws.margin, np.nan)
    best = np.nanmax(margin) if np.isfinite(margin).any() else 1.0
    limit = best if best > 0 else 1.0  # the colours span +-(the best margin): the boundary is at the middle
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8), constrained_layout=True)
    for ax, normal in zip(axes, (2, 1, 0), strict=True):
        a, b = [i for i in range(3) if i != normal]
        cut = np.take(margin, index[normal], axis=normal)  # axes (a, b)
        image = ax.pcolormesh(
            ws.axes[a], ws.axes[b], cut.T, cmap="RdYlGn", vmin=-limit, vmax=limit, shading="auto"
        )
        if np.nanmin(cut) < 0 < np.nanmax(cut):
            ax.contour(ws.axes[a], ws.axes[b], cut.T, levels=[0.0], colors="k", linewidths=1.2)
        ax.plot(reference_path[:, a], reference_path[:, b], color="#1f4e9c", lw=1.5, label="reference")
        ax.set_xlabel(f"{names[a]} (m)")
        ax.set_ylabel(f"{names[b]} (m)")
        ax.set_title(f"{names[normal]} = {ws.axes[normal][index[normal]]:.2f} m")
        ax.set_aspect("equal")
    fig.colorbar(image, ax=axes, label="tension margin (N); black: the feasible boundary")
    axes[0].legend(loc="upper right")
    fig.suptitle(f"{title}: slices (volume {ws.volume:.3f} m^3)")
    paths = [save(fig, out / "workspace_slices.png")]

    fig = plt.figure(figsize=(8.0, 7.0), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    points = ws.points()[ws.feasible]
    values = ws.margin[ws.feasible]
    step = max(1, len(points) // 6000)
    cloud = ax.scatter(*points[::step].T, c=values[::step], cmap="viridis", s=3, alpha=0.5)
    ax.plot(*reference_path.T, color="#d62728", lw=2.0, label="reference")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left")
    fig.colorbar(cloud, ax=ax, shrink=0.6, label="tension margin (N)")
    fig.suptitle(f"{title}: feasible cells")
    paths.append(save(fig, out / "workspace_3d.png"))
    return paths


def write_rerun(path: Path, ws: Workspace, reference_path: np.ndarray) -> None:
    """The feasible cells as points coloured by margin (red: at a bound, green: far from it)."""
    import rerun as rr

    points = ws.points()[ws.feasible]
    margin = ws.margin[ws.feasible]
    scale = float(margin.max()) if margin.size and margin.max() > 0 else 1.0
    s = np.clip(margin / scale, 0.0, 1.0)[:, None]
    colors = ((1 - s) * np.array([220, 60, 50]) + s * np.array([50, 190, 80])).astype(np.uint8)
    rec = rr.RecordingStream("cablesim-workspace")
    rec.save(str(path))
    radius = 0.35 * float(min(np.diff(a[:2])[0] for a in ws.axes))
    rec.log("/workspace/feasible", rr.Points3D(points, colors=colors, radii=radius), static=True)
    rec.log("/workspace/reference", rr.LineStrips3D([reference_path], colors=[(250, 200, 40)]), static=True)
    rec.flush()
