r"""The platform's stiffness (``cablesim stiffness``): how the cables' wrench changes when the
platform is displaced with the winches locked, $\delta w = -K\,\delta x$, $\delta x = [\delta c;
\delta\theta]$ (a translation and a small rotation, world frame), and the natural frequencies it
gives with the platform's inertia.

Cable $i$ pulls with $t_i\,u_i$ at $p_i = c + r_i$ ($r_i = R b_i$), $u_i = (a_i - p_i) / L_i$,
its tension set by its stretch, $t_i = k_i (L_i - L_{0,i})$ with $k_i = EA_i / L_{0,i}$ (the
tensions that hold the platform give $L_{0,i} = EA_i L_i / (EA_i + t_i)$). With
$\delta p_i = G_i\,\delta x$, $G_i = [I,\ -[r_i]_\times]$,

$$ K = \underbrace{\sum_i k_i\, G_i^T u_i u_i^T G_i}_{K_\text{cables} = J \operatorname{diag}(k) J^T}
\; + \; \underbrace{\sum_i \frac{t_i}{L_i}\, G_i^T (I - u_i u_i^T) G_i
- \sum_i \begin{bmatrix} 0 & 0 \\ 0 & [t_i u_i]_\times [r_i]_\times \end{bmatrix}}_{K_\text{geometric}}, $$

the second part the tensions' own stiffness (the cables' directions turn). The natural
frequencies are $\sqrt{\lambda}/2\pi$ of the eigenvalues of $M^{-1} K$, $M = \mathrm{diag}(m I,
I_w)$. Pott and others choose minimum tensions by them.
"""

from __future__ import annotations

import numpy as np

from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.rotations import rotation_from_euler


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def stiffness_matrix(dyn: CableRobotDynamics, pose: np.ndarray, tensions: np.ndarray):
    """(K, K_cables, K_geometric), each 6 x 6, at ``pose`` (x, y, z, roll, pitch, yaw) with the
    cables at ``tensions``."""
    p = dyn.params
    rot = rotation_from_euler(np.asarray(pose[3:], dtype=float))
    arms = (rot @ p.attachments.T).T
    vec = p.anchors - arms - np.asarray(pose[:3], dtype=float)
    lengths = np.linalg.norm(vec, axis=1)
    units = vec / lengths[:, None]
    l0 = p.ea * lengths / (p.ea + tensions)
    k = p.ea / l0
    cables, geometric = np.zeros((6, 6)), np.zeros((6, 6))
    for r, u, t, length, ki in zip(arms, units, tensions, lengths, k, strict=True):
        g = np.hstack([np.eye(3), -_skew(r)])
        uu = np.outer(u, u)
        cables += ki * g.T @ uu @ g
        geometric += (t / length) * g.T @ (np.eye(3) - uu) @ g
        geometric[3:, 3:] -= _skew(t * u) @ _skew(r)
    return cables + geometric, cables, geometric


def natural_frequencies(dyn: CableRobotDynamics, pose: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """The six natural frequencies (Hz, ascending) of the platform on ``stiffness`` at ``pose``."""
    rot = rotation_from_euler(np.asarray(pose[3:], dtype=float))
    mass = dyn.mass_matrix(rot)
    eig = np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real
    return np.sort(np.sqrt(np.maximum(eig, 0.0)) / (2 * np.pi))


def held_tensions(dyn: CableRobotDynamics, pose: np.ndarray) -> np.ndarray | None:
    """The tensions nearest the middle of their bounds that hold the platform at rest at
    ``pose`` (the least-distance QP), or None where none exist."""
    from controllers.cable.tension_distribution import distribute

    p = dyn.params
    rot = rotation_from_euler(np.asarray(pose[3:], dtype=float))
    found = distribute("qp", dyn.structure_matrix(pose[:3], rot), dyn.bias(rot, np.zeros(3)), p.tension_min,
                       p.tension_max)  # fmt: skip
    return found.tensions if found.feasible else None


def lowest_frequency_grid(dyn: CableRobotDynamics, grid, orientation: np.ndarray) -> np.ndarray:
    """The lowest natural frequency (Hz) at each feasible cell of a workspace grid (a
    :class:`~cablesim.robots.cable.wrench_workspace.Workspace` at ``orientation``), NaN elsewhere."""
    out = np.full(grid.feasible.shape, np.nan)
    points = grid.points()
    for index in zip(*np.nonzero(grid.feasible), strict=True):
        pose = np.concatenate([points[index], orientation])
        tensions = held_tensions(dyn, pose)
        if tensions is not None:
            out[index] = natural_frequencies(dyn, pose, stiffness_matrix(dyn, pose, tensions)[0])[0]
    return out


def figure(out, grid, lowest: np.ndarray, pose: np.ndarray):
    """Three slices through ``pose`` of the lowest natural frequency over the workspace."""
    from cablesim.figures import plt, save

    index = [int(np.argmin(np.abs(grid.axes[i] - pose[i]))) for i in range(3)]
    names = "xyz"
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8), constrained_layout=True)
    finite = lowest[np.isfinite(lowest)]
    top = float(finite.max()) if finite.size else 1.0
    for ax, normal in zip(axes, (2, 1, 0), strict=True):
        a, b = [i for i in range(3) if i != normal]
        cut = np.take(lowest, index[normal], axis=normal)
        image = ax.pcolormesh(
            grid.axes[a], grid.axes[b], cut.T, cmap="viridis", vmin=0.0, vmax=top, shading="auto"
        )
        ax.plot(pose[a], pose[b], "r+", ms=12, mew=2, label="the pose")
        ax.set_xlabel(f"{names[a]} (m)")
        ax.set_ylabel(f"{names[b]} (m)")
        ax.set_title(f"{names[normal]} = {grid.axes[normal][index[normal]]:.2f} m")
        ax.set_aspect("equal")
    fig.colorbar(image, ax=axes, label="lowest natural frequency (Hz); blank: not held")
    axes[0].legend(loc="upper right")
    fig.suptitle("Stiffness: the lowest natural frequency over the wrench-feasible workspace")
    return save(fig, out / "stiffness_slices.png")
