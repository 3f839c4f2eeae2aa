"""What the sinks show of the cable robot: rerun's panels and markers, the video's overlay and
camera, the cables coloured by tension (with the estimate's panel under ``task.sensing=lengths``)."""

from __future__ import annotations

from dataclasses import replace

from cablesim.protocol import Display, Marker, OverlayLine, Panel, Series
from cablesim.robots.cable import names

# Six hues that read on rerun's dark and light backgrounds alike.
CABLE_COLORS = ((70, 140, 230), (245, 140, 40), (60, 180, 90), (230, 80, 70), (170, 120, 220), (40, 190, 200))
BOUND_COLOR = (150, 150, 150)
DISPLAY = Display(
    panels=(
        Panel(
            "/tension",
            "cable tensions (N)",
            tuple(
                Series(f"/tension/cable_{i + 1}", f"cable {i + 1}", "tension", i, c)
                for i, c in enumerate(CABLE_COLORS)
            )
            + (
                Series("/tension/bounds/min", "bound", color=BOUND_COLOR, value=0.0),
                Series("/tension/bounds/max", "bound", "const_umax", color=BOUND_COLOR),
            ),
        ),
        Panel(
            "/tracking",
            "tracking error (mm, mrad)",
            (
                Series("/tracking/position_error", "position (mm)", "position_error", 0, (230, 80, 70), 1e3),
                Series(
                    "/tracking/orientation_error",
                    "orientation (mrad)",
                    "orientation_error",
                    0,
                    (70, 140, 230),
                    1e3,
                ),
            ),
        ),
    ),
    markers=(
        Marker("/world/reference/pose", "pose_ref", (250, 200, 40), 0.025, video=True),
        Marker("/world/platform_trail", "pose", (230, 80, 70), 0.004, trail=True),
    ),
    overlay=(
        OverlayLine("position error {:7.2f} mm", "position_error", 0, 1e3),
        OverlayLine("tensions {:5.1f} .. {:5.1f} N", "tension", reduce="min..max"),
    ),
    video_camera=names.CAMERA,
    eye=(3.4, -3.6, 3.0),
    look_at=(0.0, 0.0, 1.2),
    tendon_tension="tension",
    tension_limit="const_umax",
    tendon_path="/world/cables",
    tendon_slack_below=0.5,  # N: a cable under this tension is drawn as slack
)

SENSING_DISPLAY = replace(
    DISPLAY,
    panels=DISPLAY.panels
    + (
        Panel(
            "/estimation",
            "estimate - truth (mm)",
            (
                Series(
                    "/estimation/fk_position", "FK position (mm)", "fk_error_norm", 0, (245, 140, 40), 1e3
                ),
                Series(
                    "/estimation/filter_position",
                    "filter position (mm)",
                    "estimate_error_norm",
                    0,
                    (60, 180, 90),
                    1e3,
                ),
            ),
        ),
    ),
    markers=DISPLAY.markers
    + (Marker("/world/estimate/pose", "pose_estimate", (60, 180, 90), 0.02, video=True),),
)
