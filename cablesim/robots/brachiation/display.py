"""What the sinks show of the brachiation robot: rerun's joint and torque panels, the target
and the free hand's trail, the video's overlay and camera."""

from __future__ import annotations

from cablesim.protocol import Display, Marker, OverlayLine, Panel, Series
from cablesim.robots.brachiation import names

JOINT_COLORS = ((70, 140, 230), (245, 140, 40), (60, 180, 90))

DISPLAY = Display(
    panels=(
        Panel(
            "/joints",
            "joint angles (rad)",
            tuple(
                Series(f"/joints/theta_{i + 1}", f"theta {i + 1}", "theta", i, c)
                for i, c in enumerate(JOINT_COLORS)
            ),
        ),
        Panel(
            "/torque",
            "shoulder torque (N m)",
            (
                Series("/torque/applied", "applied", "ctrl", 0, (230, 80, 70)),
                Series("/torque/limit_max", "bound", "const_torque_limit", None, (150, 150, 150)),
                Series("/torque/limit_min", "bound", "const_torque_limit", None, (150, 150, 150), -1.0),
            ),
        ),
    ),
    markers=(
        Marker("/world/target", "target_xyz", (230, 60, 60), 0.03, video=True),
        Marker("/world/free_hand", "free_hand_xyz", (70, 140, 230), 0.02, trail=True),
    ),
    overlay=(
        OverlayLine("torque {:+6.1f} N m", "ctrl", 0),
        OverlayLine("grasps {:.0f}", "grasps", 0),
    ),
    video_camera=names.CAMERA,
    eye=(0.5, -2.6, 1.75),
    look_at=(0.5, 0.0, 1.55),
)
