"""What every cable controller does once a cable has gone slack (``observation.failed_cables``,
detected by the robot from the tension sensors): with five cables for six degrees of freedom
the input-output map ``y'' = P + W u`` loses rank, so no controller can place all six
accelerations. Each falls back to holding what it can: the PD output ``v`` of the reference
(Kp = w^2, Kd = 2 w, w = 2 rad/s) and the tensions of the remaining cables that come closest
to it in least squares within their bounds,

    min_u |W_r u_r - (v - P)|^2,  0 <= u_r <= umax   (scipy's bounded least squares),

the failed cables commanded 0. The status is ``softened`` (a relaxed problem, solved: not a
solver failure), its detail names the cables."""

from __future__ import annotations

import numpy as np

from cablesim.protocol import Status, StepResult

FALLBACK_NATURAL_FREQUENCY = 2.0  # rad/s: gentle, five cables cannot place six accelerations


def any_failed(obs) -> bool:
    failed = getattr(obs, "failed_cables", None)
    return failed is not None and bool(failed.any())


def hold_what_it_can(dyn, obs) -> StepResult:
    from scipy.optimize import lsq_linear

    failed = np.asarray(obs.failed_cables, dtype=bool)
    pose, rate, acc = (a[0] for a in obs.reference.sample(obs.t))
    w = FALLBACK_NATURAL_FREQUENCY
    v = acc + 2 * w * (rate - obs.pose_rate) + w * w * (pose - obs.pose)
    drift, gain = dyn.output_affine(obs.pose, obs.pose_rate)
    keep = ~failed
    umax = dyn.params.tension_max
    u = np.zeros(failed.size)
    if keep.any():
        solution = lsq_linear(
            gain[:, keep], v - drift, bounds=(np.zeros(keep.sum()), umax[keep]), method="bvls"
        )
        u[keep] = solution.x
        residual = float(np.linalg.norm(gain[:, keep] @ solution.x - (v - drift)))
    else:
        residual = float(np.linalg.norm(v - drift))
    names = ", ".join(str(i + 1) for i in np.flatnonzero(failed))
    return StepResult(
        command=u,
        status=Status.SOFTENED,
        detail=f"cable {names} slack: bounded least-squares tensions on the others",
        extra={"fallback": 1.0, "acceleration_residual": residual},
    )
