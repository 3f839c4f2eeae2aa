"""The recovery the supervisor (controllers/cable/recovery_supervisor.py) runs once a cable has
gone slack (``observation.failed_cables``, detected by the robot from the tension sensors); its
tuning is :class:`~controllers.cable.recovery_settings.RecoverySettings` (``controller.recovery.*``).

With five cables for six degrees of freedom the input-output map ``y'' = P + W u`` of §4 loses
rank: no controller can place all six accelerations, and input-output linearization of five
outputs would leave the sixth as undamped zero dynamics. A level platform cannot rest on five
cables at all; it rests only at orientations where the weight lies in the span of the five
remaining columns of J (cablesim/robots/cable/five_cable_statics.py), typically 50-60 deg of
yaw away. So the recovery sees the full state and lets the platform turn:

1. **Path.** At detection, the motion to rest with the least excursion from where the cable
   snapped, tilted at most ``path_tilt_max``, ending at a resting pose with the five tensions inside their
   bounds: one optimal control problem on the five-cable model, whose end chooses the resting
   orientation (controllers/cable/recovery_plan.py). Where compute takes simulated time, the
   path is planned in a worker and, until it lands, the MPC follows a *template*: the path to
   rest for that cable from the reference's state nearest in time (planned before the run every
   ``template_every`` s along the reference), moved to where the cable snapped
   (controllers/cable/recovery_worker.py).
2. **Hold.** A nonlinear MPC on the five-cable model by real-time iterations (one Gauss-Newton
   step a tick; ``first_iterations`` on the first, from the path) follows the path and then
   holds its end: states x = [y; y'] and tensions per stage of ``stage`` s over ``horizon``
   stages, multiple shooting with one RK4 step a stage and its exact Jacobians
   (controllers/cable/five_cable_step.py), the defects condensed, the cost
   sum |x_k - x_path(t_k)|^2_Q + r |u_k - u_path(t_k)|^2 (r: ``tension_weight``) with the
   Riccati solution at the path's end as the terminal weight, 0 <= u <= umax as bounds and the
   tilt <= ``tilt_max`` linearized per stage (DAQP; after a QP it cannot solve, or a diverging
   iteration, the plan starts again from one that stays where the platform is; a second failure
   keeps it: status ``fallback``). The failed cables are commanded 0.
3. **Track.** Once at rest (the criterion's rest: ``RECOVERY.still`` held ``rest_hold_s``), the
   position target moves towards the reference at ``approach_speed`` and then follows it, wherever the
   platform can rest there within the tilt bound (the orientation target continued from the
   last one); elsewhere it holds the last such point.

The status is ``softened`` (a relaxed task, not a solver failure); the detail names the cables.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cablesim.errors import SolverError
from cablesim.lazy import lazy_module
from cablesim.protocol import Status, StepResult
from cablesim.robots.cable.five_cable_statics import resting_orientations, tilt_grid
from cablesim.robots.cable.recovery_criteria import RECOVERY
from controllers.cable.five_cable_step import Rk4Step, numpy_step
from controllers.cable.recovery_plan import RecoveryPath
from controllers.cable.recovery_settings import RecoverySettings
from controllers.common.condensing import condense
from controllers.common.qp import QpStatus, solve_dense

linalg = lazy_module("scipy.linalg")


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def rest_target(
    dyn, failed, settings: RecoverySettings, position, eta_now, pairs, yaw_range=None, yaw_samples=12
):
    """The resting orientation at ``position`` nearest ``eta_now`` (roll and pitch in ``pairs``,
    yaw in ``yaw_range`` at ``yaw_samples``, default all yaws at the statics' own sampling) with
    the five tensions inside their margins, and those tensions; (None, None) where there is none."""
    failed = np.asarray(failed, bool)
    margin = settings.tension_margin
    umax = dyn.params.tension_max
    kwargs = {} if yaw_range is None else {"yaw_range": yaw_range, "yaw_samples": yaw_samples}
    eq = resting_orientations(dyn, position, failed, pairs, margin, umax - margin, **kwargs)
    if not len(eq):
        return None, None
    i = eq.nearest(eta_now, settings.target_tilt_cost)
    eta = eq.eta[i].copy()
    eta[2] = eta_now[2] + _wrap(eta[2] - eta_now[2])  # the yaw nearest the current one
    return eta, eq.tensions[i, np.flatnonzero(~failed)]


def terminal_weight(dyn, failed, x_end, u_end, settings: RecoverySettings, step=None) -> np.ndarray:
    """The MPC's terminal weight at a resting state ``x_end`` on six tensions ``u_end``: the
    discrete Riccati solution of its stage (linearized by ``step``, an :class:`Rk4Step`, or by
    :func:`numpy_step`), or 10 Q where there is none."""
    keep = np.flatnonzero(~np.asarray(failed, bool))
    q, r, h = np.diag(settings.state_weights()), settings.tension_weight, settings.stage
    if step is None:
        _, ad, bd = numpy_step(dyn, x_end[None], u_end[None], h)
    else:
        _, ad, bd = step(x_end[None], u_end[None])
    try:
        return linalg.solve_discrete_are(ad[0], bd[0][:, keep], q * h, r * h * np.eye(keep.size))
    except (np.linalg.LinAlgError, ValueError):
        return 10.0 * q


class FiveCableRecovery:
    """The recovery of the module docstring: one per failure, created on detection."""

    def __init__(
        self,
        dyn,
        period: float,
        failed: np.ndarray,
        obs,
        step: Rk4Step,
        path: RecoveryPath | None,
        settings: RecoverySettings,
        first_iterations: bool = True,
        planned: bool = True,
    ):
        """``path``: the path to rest planned from ``obs`` (:class:`RecoveryPlanner`; None: there
        is none, a :class:`SolverError`), or a template while it is planned elsewhere
        (``planned`` False; controllers/cable/recovery_worker.py); ``first_iterations``: as
        :meth:`adopt`'s."""
        self.dyn = dyn
        self.settings = s = settings
        self.q = s.state_weights()
        self.q_root = np.sqrt(self.q)
        self.period = period
        self.step_function = step
        self.failed = np.asarray(failed, bool).copy()
        self.keep = np.flatnonzero(~self.failed)
        self.umax = dyn.params.tension_max
        self.block_lengths = s.block_lengths()
        self.block_starts = np.concatenate([[0], np.cumsum(self.block_lengths)[:-1]])
        self.block_of_stage = np.repeat(np.arange(self.block_lengths.size), self.block_lengths)
        self.block_regularization = np.diag(  # on the blocks' corrections, each as its stages
            (s.tension_weight + s.correction_weight) * np.repeat(self.block_lengths, self.keep.size)
        )
        self.rest_since: float | None = None
        self.tracking = False
        self.on_reference = False  # tracking, and the target has reached the reference
        self.ticks = 0
        self.solved, self.unsolved = True, 0  # the last QP's outcome; ticks that kept the plan
        self.adopt(path, obs, first_iterations, planned)

    def adopt(
        self, path: RecoveryPath | None, obs, first_iterations: bool = True, planned: bool = True
    ) -> None:
        """Track ``path`` (planned from the state at detection; ``planned`` False: a template,
        planned from elsewhere) from this tick on, after
        ``first_iterations`` iterations on this tick (else one: a tick that fits its period)."""
        if path is None:
            raise SolverError(
                f"cable {self._names()} failed where five cables cannot bring the platform to rest "
                f"within {max(self.settings.path_times):g} s with tilt <= "
                f"{math.degrees(self.settings.path_tilt_max):.0f} deg"
            )
        self.path, self.planned = path, planned
        self.in_flight = not planned  # a template: the path planned from the detection state not landed yet
        end = path.states[-1]
        self.position, self.eta = end[:3].copy(), end[3:6].copy()
        self.u_eq = path.tensions[-1, self.keep].copy()
        terminal = self._terminal() if path.terminal is None else path.terminal
        self.terminal_root = np.linalg.cholesky(terminal).T  # P = root' root
        self.states, self.plan = self._path_reference(obs.t)  # the path as the first plan
        self.states[0] = np.concatenate([obs.pose, obs.pose_rate])
        self.plan_time = obs.t  # the time of the plan's first stage
        self.first = first_iterations

    def prefers(self, path: RecoveryPath | None, obs) -> bool:
        """Whether to take over ``path`` (landed while a template is followed): not once at rest
        (its resting orientation would be a new target, the turn there a second recovery), and
        only where the platform is nearer ``path``'s state now than the template's (in Q)."""
        if path is None or self.tracking:
            return path is None and not self.tracking  # no path: adopt's error, unless at rest
        x = np.concatenate([obs.pose, obs.pose_rate])

        def distance(followed: RecoveryPath) -> float:
            error = x - followed.states_at(obs.t)
            error[3:6] = _wrap(error[3:6])
            return float(self.q @ error**2)

        return distance(path) <= distance(self.path)

    def landed(self, path: RecoveryPath | None, obs) -> None:
        """The path planned from the detection state has landed: follow it where :meth:`prefers`
        it, else go on with the template."""
        self.in_flight = False
        if self.prefers(path, obs):
            self.adopt(path, obs, first_iterations=False)  # None: no path, its error

    def _names(self) -> str:
        return ", ".join(str(i + 1) for i in np.flatnonzero(self.failed))

    # -- targets -------------------------------------------------------------------------
    def _target(self, position, eta_now, pairs, yaw_range):
        return rest_target(self.dyn, self.failed, self.settings, position, eta_now, pairs, yaw_range)

    def _continue_target(self, position) -> bool:
        """Move the target to ``position`` with the orientation continued from the last one."""
        step = math.radians(self.settings.target_tilt_step_deg)
        pairs = tilt_grid(self.settings.path_tilt_max, step / 2, centre=self.eta[:2], span=step)
        yaw = self.eta[2]
        eta, u_eq = self._target(position, self.eta, pairs, (yaw - 0.2, yaw + 0.2))
        if eta is None:
            return False
        self.position, self.eta, self.u_eq = np.array(position, float), eta, u_eq
        return True

    def _approach(self, obs) -> None:
        """Track: move the target towards the reference's position at ``approach_speed``, as
        far as the platform can rest on the way."""
        goal = obs.reference.sample(obs.t)[0][0, :3]
        gap = goal - self.position
        distance = float(np.linalg.norm(gap))
        if distance < 1e-9:
            return
        reach = self.settings.approach_speed * self.period * self.settings.retarget_ticks
        arrived = distance <= reach
        moved = self._continue_target(goal if arrived else self.position + gap * (reach / distance))
        self.on_reference = arrived and moved

    # -- the plan ------------------------------------------------------------------------
    def _path_reference(self, t: float):
        """The path's states at t + stage k (k = 0..horizon, interpolated; the rest pose after its
        end) and its tensions on the stages from those nodes (the resting ones after its end)."""
        horizon, stage = self.settings.horizon, self.settings.stage
        times = t + stage * np.arange(horizon + 1)
        grid = (times - self.path.t0) / self.path.step
        states = self.path.states_at(times)
        states[grid >= len(self.path.states) - 1] = np.concatenate([self.position, self.eta, np.zeros(6)])
        index = np.floor(grid[:-1] + 1e-9).astype(int)
        tensions = self.path.tensions[np.clip(index, 0, len(self.path.tensions) - 1)][:, self.keep]
        tensions[index >= len(self.path.tensions)] = self.u_eq
        return states, tensions

    def _shift(self, t: float) -> None:
        """Re-time the plan to start at ``t``: states interpolated, tensions held per stage."""
        horizon = self.settings.horizon
        offset = (t - self.plan_time) / self.settings.stage
        if offset <= 0:
            return
        grid = np.arange(horizon + 1) + offset
        old = np.arange(horizon + 1)
        self.states = np.stack([np.interp(grid, old, column) for column in self.states.T], axis=1)
        self.plan = self.plan[np.minimum(np.floor(grid[:-1]).astype(int), horizon - 1)]
        self.plan_time = t

    def _full(self, tensions: np.ndarray) -> np.ndarray:
        """Five-cable tensions (n, 5) as six (the failed ones 0)."""
        full = np.zeros((tensions.shape[0], self.failed.size))
        full[:, self.keep] = tensions
        return full

    def _terminal(self) -> np.ndarray:
        """The discrete Riccati solution at the target, linearized there."""
        x = np.concatenate([self.position, self.eta, np.zeros(6)])
        return terminal_weight(
            self.dyn, self.failed, x, self._full(self.u_eq[None])[0], self.settings, self.step_function
        )

    # -- the tick ------------------------------------------------------------------------
    def _at_rest(self, obs) -> bool:
        if not RECOVERY.still(obs.velocity, obs.omega):
            self.rest_since = None
            return False
        self.rest_since = obs.t if self.rest_since is None else self.rest_since
        return obs.t - self.rest_since >= RECOVERY.rest_hold_s - 1e-9

    def step(self, obs) -> StepResult:
        start = time.perf_counter()
        if not self.tracking and self._at_rest(obs):
            self.tracking = True
        s, horizon = self.settings, self.settings.horizon
        if self.tracking and self.ticks % s.retarget_ticks == 0:
            self._approach(obs)  # every retarget_ticks ticks: the statics search of the target
        self.ticks += 1
        reference = np.zeros((horizon, 12))
        reference[:, :3], reference[:, 3:6] = self.position, self.eta
        u_reference = np.tile(self.u_eq, (horizon, 1))
        if self.on_reference:  # the reference's positions and velocities along the horizon
            pose, rate, _ = obs.reference.sample(obs.t + s.stage * np.arange(1, horizon + 1))
            reference[:, :3], reference[:, 6:9] = pose[:, :3], rate[:, :3]
        elif not self.tracking:  # the path to rest, then its end
            states, u_reference = self._path_reference(obs.t)
            reference = states[1:]
        x = np.concatenate([obs.pose, obs.pose_rate])
        self._shift(obs.t)
        for _ in range(s.first_iterations if self.first else 1):
            with np.errstate(over="ignore", invalid="ignore"):  # a diverging iteration is caught below
                u_keep = self._iterate(x, reference, u_reference)
            if not (self.solved and np.isfinite(self.states).all() and np.isfinite(u_keep).all()):
                # the iteration diverged or its QP failed: start again from a plan that stays here
                self.states, self.plan = np.tile(x, (horizon + 1, 1)), np.tile(self.u_eq, (horizon, 1))
                with np.errstate(over="ignore", invalid="ignore"):
                    u_keep = self._iterate(x, reference, u_reference)
                if not np.isfinite(u_keep).all():
                    raise SolverError(f"five-cable recovery diverged (cable {self._names()})")
        self.first = False
        if not self.solved:
            self.unsolved += 1
        command = np.zeros(self.failed.size)
        command[self.keep] = u_keep
        return StepResult(
            command=command,
            status=Status.SOFTENED if self.solved else Status.FALLBACK,
            detail=f"cable {self._names()} slack: five-cable recovery "
            + (
                "tracking"
                if self.tracking
                else "following its path to rest"
                if self.planned
                else "following a template, its path in flight"
                if self.in_flight
                else "following a template (kept over the path that landed)"
            ),
            solver_time_s=time.perf_counter() - start,
            prediction=self.states[1:, :6],
            extra={
                "fallback": 1.0,
                "recovery_tracking": float(self.tracking),
                "recovery_on_reference": float(self.on_reference),
                "recovery_target_yaw": float(self.eta[2]),
                "recovery_unsolved_ticks": float(self.unsolved),
            },
        )

    def _iterate(self, x: np.ndarray, reference: np.ndarray, u_reference: np.ndarray) -> np.ndarray:
        """One real-time iteration (module docstring, 2.): linearize at the plan's states and
        tensions, condense the corrections with the defects d_k = F(x_k, u_k) - x_(k+1), solve
        the QP on the tension corrections, one per block of ``input_blocks`` (held over its
        stages), keep the corrected plan; the first stage's tensions."""
        n, m = self.settings.horizon, self.keep.size
        starts, lengths = self.block_starts, self.block_lengths
        nb = starts.size * m  # the QP's variables
        states, plan = self.states, self.plan
        states[0] = x
        moved, ad, bd = self.step_function(states[:-1], self._full(plan))
        bd = bd[:, :, self.keep]
        # the corrections, driven by the defects, one a block
        condensed = condense(ad, bd, moved - states[1:], self.block_of_stage)
        sens = condensed.inputs  # d x_(k+1) / d (the blocks' corrections)
        offset = states[1:] + condensed.offset  # x_(k+1) with its correction at du = 0
        error = offset - reference
        error[:, 3:6] = _wrap(error[:, 3:6])
        stages = (self.q_root[:, None] * sens[:-1]).reshape(-1, nb)
        scaled = np.concatenate([stages, self.terminal_root @ sens[-1]])
        residual = np.concatenate([(self.q_root * error[:-1]).ravel(), self.terminal_root @ error[-1]])
        r = self.settings.tension_weight
        hessian = scaled.T @ scaled + self.block_regularization
        linear = scaled.T @ residual + r * np.add.reduceat(plan - u_reference, starts, axis=0).ravel()
        upper = np.minimum.reduceat(self.umax[self.keep] - plan, starts, axis=0).ravel()
        lower = np.maximum.reduceat(-plan, starts, axis=0).ravel()
        # tilt <= tilt_max: cos(roll) cos(pitch) >= cos(tilt_max), linearized at each stage
        roll, pitch = offset[:, 3], offset[:, 4]
        gradient = np.stack([-np.sin(roll) * np.cos(pitch), -np.cos(roll) * np.sin(pitch)], axis=1)
        rows = np.einsum("kj,kjv->kv", gradient, sens[:, 3:5])
        headroom = np.cos(roll) * np.cos(pitch) - math.cos(self.settings.tilt_max)  # rows @ du >= -headroom
        result = solve_dense(hessian, linear, lower, upper, rows, -headroom, np.full(n, 1e30))
        if result.status == QpStatus.INFEASIBLE:  # the tilt bound cannot be met: the best without it
            result = solve_dense(hessian, linear, lower, upper)
        if not result.solved:  # ill-conditioned (a far linearization): once more, more strongly regularized
            damping = 1e-6 * float(np.trace(hessian)) / nb
            result = solve_dense(hessian + damping * np.eye(nb), linear, lower, upper)
        self.solved = result.solved
        if not self.solved:  # keep the plan: its next tensions
            return self.plan[0].copy()
        du = np.asarray(result.x)
        self.states[1:] = offset + sens @ du
        self.plan = np.clip(plan + np.repeat(du.reshape(-1, m), lengths, axis=0), 0.0, self.umax[self.keep])
        return self.plan[0].copy()
