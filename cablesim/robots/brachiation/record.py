"""What a brachiation run records and concludes besides its metrics
(:mod:`cablesim.robots.brachiation.metrics`): its trace's columns, its run-health criteria and
its robustness battery with its success criterion."""

from __future__ import annotations

from cablesim.protocol import RobustnessLevels

ABOVE_LINE_DEGRADED_M = 0.05  # run health: a hand this far above the line is "degraded"
ABOVE_LINE_FAILED_M = 0.25  # and this far "failed"

TRACE_SCHEMA = {
    "theta": "paper coordinates theta1..3 of the fixed hand's chain (rad), eq. (1)",
    "theta_dot": "their rates (rad/s)",
    "fixed_hand": "the grasping hand, 1 or 2",
    "grasps": "grasps made so far",
    "hand_1": "hand 1 position (x, z) in the world (m)",
    "hand_2": "hand 2 position (x, z) in the world (m)",
    "free_hand_xyz": "the free hand in the world (x, y, z) (m)",
    "target": "target grasp point (x, z) in the world (m): the controller's when it names one",
    "target_xyz": "the same as a world point (x, y, z) (m)",
    "free_hand_model_error": "|free hand from MuJoCo - from the analytic chain| (m)",
    "joint_q": "MuJoCo's theta1..3 joint positions (hand 1's chain) (rad)",
    "const_line_height": "height of the line (m)",
    "const_torque_limit": "shoulder torque bound (N m), the motor's ctrlrange",
    "const_theta_max": "theta2 stop (rad), the joint's range",
    "const_catch_line_tolerance": "catch rule: free hand within this of the line (m)",
    "const_catch_target_radius": "catch rule: and within this of the target, NaN when off (m)",
    "const_catch_min_advance": "catch rule: at least this far ahead of the fixed hand (m)",
    "const_catch_min_interval": "catch rule: at least this long after the last switch (s)",
    "const_grasp_step": "target grasp point ahead of the fixed hand (m)",
    "const_obstacle_margin": "catch rule: no grasp within this of an obstacle (m)",
    "const_obstacles": "obstacles along the line, a row each: start x, end x, radius (m), 1 if a sphere",
    "const_line_end": "the line's end: no grasp beyond it (m; inf: none)",
    "grasps_refused": "catches refused on an obstacle (or its margin) so far",
    "obstacle_contact_steps": "physics steps with a contact between the robot and an obstacle so far",
    "obstacle_clearance": "least distance of a link capsule to an obstacle within 2 m (m; NaN: none)",
    "line_z": "flexible line: its nodes' heights (m)",
    "line_at_hands": "flexible line: its height under hand 1 and hand 2 (m)",
    "line_deflection": "flexible line: how far it hangs below its rest shape under the fixed hand (m)",
    "line_energy": "flexible line: its kinetic and potential energy above its rest shape (J)",
    "const_line_x": "flexible line: its nodes' x (m)",
    "const_line_rest_z": "flexible line: its nodes' heights at rest without the robot (m)",
    "const_line_tension": "flexible line: its horizontal tension H (N)",
    "event_line_z": "flexible line: its height under the event's point (m)",
    "event_hand": "the hand of each grasp / release event",
    "event_x": "its x position (m)",
    "event_z": "its height (m)",
    **{
        f"event_rate{i}_{when}": f"theta{i} rate of the {chain} chain {when} the switch's impact (rad/s); "
        "a grasp and its release share it"
        for i in (1, 2, 3)
        for when, chain in (("before", "old"), ("after", "new"))
    },
}

LEVELS = RobustnessLevels(  # cablesim robustness (cablesim/sweeps/robustness.py)
    controllers=("swing-rti",),  # nmpc by --controller (about ten minutes: docs/sweeps.md)
    duration=12.0,
    model_parameters={"plant.arm_mass": 1.2, "plant.body_mass": 3.0, "plant.friction": 0.05},
    sensor_noise=(1e-3, 3e-3, 1e-2),
    push_force=(1.0, 3.0, 10.0),
    push_duration=0.1,
    push_interval=2.0,
    actuator_noise=("plant.torque_noise", (0.3, 0.6, 1.1)),  # N m, up to RealAIGym's 1.1
    actuator_response=("plant.torque_response", (0.1, 0.5, 1.5, 2.0)),  # RealAIGym's range of k
)


def robustness_success(row: dict) -> bool:
    """at least one strict forward grasp per 4 s of the run and the free hand never more
    than 5 cm above the line."""
    grasps, above, sim = row.get("grasps"), row.get("hand_above_line_max_m"), row.get("sim_time_s")
    if grasps is None or above is None or not sim:
        return False
    return grasps >= int(sim // 4.0) and above <= 0.05


def health(metrics: dict) -> list[tuple[str, str]]:
    """A hand above the line (the line would stop it: the model is left) by over 5 cm
    (degraded) or 25 cm (failed); the theta2 stop passed by over 1 mrad (degraded); stranded
    short of the line's end (failed)."""
    out = []
    if metrics.get("stranded_at_m") is not None:
        out.append(("failed", f"stranded at x = {metrics['stranded_at_m']:.3g} m, short of the line's end"))
    above = metrics.get("hand_above_line_max_m", 0.0)
    if above > ABOVE_LINE_FAILED_M:
        out.append(("failed", f"a hand rose {above:.3g} m above the line"))
    elif above > ABOVE_LINE_DEGRADED_M:
        out.append(("degraded", f"a hand rose {above * 1e2:.3g} cm above the line"))
    if metrics.get("joint_limit_excess_max_rad", 0.0) > 1e-3:
        excess = metrics["joint_limit_excess_max_rad"]
        out.append(("degraded", f"theta2 passed its stop by {excess:.3g} rad"))
    return out
