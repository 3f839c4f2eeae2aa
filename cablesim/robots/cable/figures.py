"""Figures of a cable-robot run, the counterparts of paper 000's: Fig. 4, desired vs actual
position and orientation (six panels); Fig. 5, the six cable tensions with their bounds."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablesim.figures import SIZE_IN, plt, save, title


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
    title(fig, metrics, "Platform pose (paper 000 Fig. 4)")
    paths = [save(fig, out / "fig4_pose.png")]

    tension = trace["tension"]
    umax = trace["const_umax"]
    fig, axes = plt.subplots(2, 3, figsize=SIZE_IN, sharex=True, sharey=True, constrained_layout=True)
    for i, ax in enumerate(axes.ravel()):
        ax.plot(t, tension[:, i], lw=1.4, label="applied")
        ax.plot(t, trace["command"][:, i], ":", lw=1.0, label="requested")
        ax.axhline(0.0, color="k", lw=0.8, ls="--", label="bounds")
        ax.axhline(umax[i], color="k", lw=0.8, ls="--")
        ax.set_title(f"cable {i + 1}")
        ax.set_ylabel("tension (N)")
        ax.grid(alpha=0.3)
        if i >= 3:
            ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="best")
    title(fig, metrics, "Cable tensions (paper 000 Fig. 5)")
    paths.append(save(fig, out / "fig5_tensions.png"))
    if "fk_error" in trace:
        paths.append(estimation_figure(trace, metrics, out))
    return paths


def estimation_figure(trace: dict, metrics: dict, out: Path) -> Path:
    """With task.sensing=lengths: the FK's and the filter's error against the truth, and the
    tracking error the controller achieved from them."""
    t = trace["t"]
    fig, axes = plt.subplots(1, 3, figsize=SIZE_IN, sharex=True, constrained_layout=True)
    parts = (("position", slice(0, 3), 1e3, "mm"), ("orientation", slice(3, 6), 1e3, "mrad"))
    for ax, (name, rows, scale, unit) in zip(axes[:2], parts, strict=True):
        for key, label in (("fk_error", "forward kinematics"), ("estimate_error", "Kalman filter")):
            ax.plot(t, scale * np.linalg.norm(trace[key][:, rows], axis=1), lw=1.0, label=label)
        ax.set_ylabel(f"{name} error of the estimate ({unit})")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    axes[2].semilogy(t, 1e3 * np.maximum(trace["position_error"], 1e-9), lw=1.2)
    axes[2].set_ylabel("tracking error of the true pose (mm)")
    axes[2].set_xlabel("time (s)")
    axes[2].grid(alpha=0.3, which="both")
    title(fig, metrics, "Pose from the measured cable lengths")
    return save(fig, out / "estimation.png")
