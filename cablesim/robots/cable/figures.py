"""Figures of a cable-robot run, the counterparts of paper 000's: Fig. 4, desired vs actual
position and orientation (six panels); Fig. 5, the six cable tensions with their bounds."""

from __future__ import annotations

from pathlib import Path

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
    return paths
