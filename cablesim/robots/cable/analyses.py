"""The cable robot's own commands (``cablesim workspace``, ``cablesim train-fk``) and API
functions (``cablesim.workspace(...)``, ``cablesim.train_fk(...)``): each an analysis object
with its arguments, its run and its report (:class:`cablesim.protocol.Analysis`)."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from cablesim.errors import SettingsError
from cablesim.protocol import Analysis, AnalysisReport, Scenario
from cablesim.robots.cable.recovery_criteria import RECOVERY
from cablesim.robots.cable.reference import make_reference, reference_positions
from cablesim.setting_fields import apply_overrides


def _floats(n: int):
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated numbers") from None
        if len(values) != n or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated finite numbers")
        return values

    return parse


def _report_lines(summary: dict, out: Path, rerun: Path | None, first: list[tuple[str, str]]):
    lines = [
        *first,
        ("written", f"{out / 'workspace.json'}, {', '.join(summary['figures'])}"),
    ]
    if rerun is not None:
        lines.append(("rerun recording", str(rerun)))
    return tuple(lines)


class WorkspaceAnalysis:
    """The wrench-feasible workspace at a fixed orientation (:mod:`cablesim.robots.cable.workspace`);
    with ``failed_cable`` the post-failure workspace, where the other cables hold the platform at
    rest at some orientation tilted at most ``max_tilt_deg``
    (:mod:`cablesim.robots.cable.failure_workspace`)."""

    name = "workspace"
    help = "wrench-feasible workspace of a cable robot: where tensions in [0, umax] hold the platform"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--orientation", type=_floats(3), default=(0.0, 0.0, 0.0), metavar="R,P,Y",
            help="fixed platform orientation, Z-Y-X Euler angles in rad (default: level)",
        )  # fmt: skip
        parser.add_argument(
            "--wrench", type=_floats(6), default=(0.0,) * 6, metavar="FX,FY,FZ,MX,MY,MZ",
            help="extra external wrench on the platform besides gravity (N, N m)",
        )  # fmt: skip
        parser.add_argument(
            "--resolution", type=int, metavar="M", help="M x M x M grid cells (40; 16 with --failed-cable)"
        )
        parser.add_argument(
            "--failed-cable", type=int, metavar="I",
            help="the post-failure workspace: where the other cables can hold the platform at rest",
        )  # fmt: skip
        parser.add_argument(
            "--max-tilt", type=float, default=RECOVERY.tilt_deg, metavar="DEG",
            help=f"with --failed-cable: the largest tilt of those orientations ({RECOVERY.tilt_deg:g} deg)",
        )  # fmt: skip
        parser.add_argument(
            "--rerun", metavar="FILE.rrd", help="also save the feasible cells as a rerun recording"
        )
        parser.add_argument("--out", required=True, help="output folder (workspace.json and figures)")

    def options(self, args: argparse.Namespace) -> dict[str, Any]:
        if args.failed_cable is not None and args.orientation != (0.0, 0.0, 0.0):
            raise SettingsError(
                "--failed-cable takes no --orientation: the platform rests at whichever it can"
            )
        return {
            "out": args.out, "orientation": args.orientation, "wrench": args.wrench,
            "resolution": args.resolution, "rerun": args.rerun, "failed_cable": args.failed_cable,
            "max_tilt_deg": args.max_tilt,
        }  # fmt: skip

    def run(
        self,
        scenario: Scenario,
        task: Any,
        model: Any,
        *,
        out: str | Path,
        orientation: tuple[float, float, float] = (0.0, 0.0, 0.0),
        wrench: tuple[float, ...] = (0.0,) * 6,
        resolution: int | None = None,
        rerun: str | Path | None = None,
        failed_cable: int | None = None,
        max_tilt_deg: float = RECOVERY.tilt_deg,
    ) -> AnalysisReport:
        """workspace.json, its figures and an optional rerun recording in ``out``; the summary
        and its lines (the grid's size and time first)."""
        from cablesim.outputs import check_dir, check_file

        start = time.perf_counter()
        n = resolution if resolution is not None else (40 if failed_cable is None else 16)
        if n < 2:
            raise SettingsError(f"--resolution must be at least 2, got {n}")
        out = check_dir(Path(out), "--out")
        rerun = check_file(Path(rerun), "--rerun") if rerun is not None else None
        out.mkdir(parents=True, exist_ok=True)
        if failed_cable is None:
            summary, lines = self._nominal(model, task, scenario.duration, orientation, wrench, n, out, rerun)
        else:
            summary, lines = self._failed(
                model, task, scenario.duration, wrench, n, out, rerun, failed_cable, max_tilt_deg
            )
        grid = ("grid", f"{n} x {n} x {n} cells ({time.perf_counter() - start:.2f} s)")
        return AnalysisReport(summary, (("scenario", scenario.name), grid, *lines))

    @staticmethod
    def _nominal(model, task, duration, orientation, wrench, n, out, rerun):
        from cablesim.robots.cable import workspace as ws

        grid, meta = ws.compute(model, tuple(orientation), tuple(wrench), n)
        reference = ws.reference_check(model, task, duration, tuple(wrench))
        summary = ws.write(out, grid, meta, reference, n)
        path = reference_positions(make_reference(task, model), duration)
        summary["figures"] = [str(p) for p in ws.figures(out, grid, path)]
        if rerun is not None:
            ws.write_rerun(rerun, grid, path)
        ref = summary["reference"]
        if ref["inside"]:
            where = (
                f"inside (smallest margin {ref['min_margin_N']:.2f} N at t = {ref['min_margin_t_s']:.2f} s)"
            )
        else:
            spans = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in ref["outside_intervals_s"])
            where = f"leaves it at t = {ref['first_exit_t_s']:.2f} s (outside {spans})"
        first = [
            ("feasible volume", f"{summary['volume_m3']:.4f} m^3 ({summary['feasible_cells']} cells)"),
            ("reference", where),
        ]
        return summary, _report_lines(summary, out, rerun, first)

    @staticmethod
    def _failed(model, task, duration, wrench, n, out, rerun, cable, max_tilt_deg):
        from cablesim.robots.cable import failure_workspace as fws
        from cablesim.robots.cable import workspace as ws

        if np.any(np.asarray(wrench, float) != 0):
            raise SettingsError("--failed-cable takes no --wrench (the platform holds its weight only)")
        grid, meta = fws.compute(model, cable, max_tilt_deg, n)
        reference = fws.reference_check(model, task, duration, cable, max_tilt_deg)
        summary = ws.write(out, grid, meta, reference, n)
        path = reference_positions(make_reference(task, model), duration)
        title = f"Post-failure workspace, cable {cable} failed, tilt <= {max_tilt_deg:g} deg"
        summary["figures"] = [str(p) for p in ws.figures(out, grid, path, title)]
        if rerun is not None:
            ws.write_rerun(rerun, grid, path)
        first = [
            ("failed cable", f"{cable} (resting orientations with tilt <= {max_tilt_deg:g} deg)"),
            ("feasible volume", f"{summary['volume_m3']:.4f} m^3 ({summary['feasible_cells']} cells)"),
            ("reference inside", f"{100 * reference['fraction_inside']:.1f} % of {reference['samples']}"),
        ]
        return summary, _report_lines(summary, out, rerun, first)


FK_OPTIONS = {
    "samples": "fk_samples",
    "layers": "fk_layers",
    "seed": "fk_seed",
    "iterations": "fk_iterations",
}


class FkTraining:
    """The forward-kinematics network of the task's workspace (:mod:`cablesim.robots.cable.fk_network`),
    trained once and cached; its options are the task's ``fk_*`` settings."""

    name = "train-fk"
    help = "train the forward-kinematics network of a scenario's task"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        from cablesim.commands.common import seed_number

        parser.add_argument("--samples", type=int, help="training poses (task.fk_samples)")
        parser.add_argument("--layers", help="hidden layer sizes, e.g. 64,64 (task.fk_layers)")
        parser.add_argument(
            "--seed", type=seed_number, help="seed of the poses and the weights (task.fk_seed)"
        )
        parser.add_argument("--iterations", type=int, help="L-BFGS iterations (task.fk_iterations)")
        parser.add_argument(
            "--retrain", action="store_true", help="train even when the cache holds the network"
        )
        parser.add_argument("--quiet", action="store_true", help="no progress bar")

    def options(self, args: argparse.Namespace) -> dict[str, Any]:
        from cablesim.commands.common import TrainingBar

        given = {name: getattr(args, name) for name in FK_OPTIONS if getattr(args, name) is not None}
        return {**given, "retrain": args.retrain, "progress": None if args.quiet else TrainingBar()}

    def run(
        self,
        scenario: Scenario,
        task: Any,
        model: Any,
        *,
        samples: int | None = None,
        layers: str | tuple[int, ...] | None = None,
        seed: int | None = None,
        iterations: int | None = None,
        retrain: bool = False,
        progress=None,
    ) -> AnalysisReport:
        """Train (or read from the cache) the network; its cache file, whether it was cached,
        and its held-out accuracy."""
        from cablesim.robots.cable import fk_network

        given = {"samples": samples, "layers": layers, "seed": seed, "iterations": iterations}
        overrides = {
            FK_OPTIONS[k]: ",".join(str(x) for x in v) if isinstance(v, tuple | list) else str(v)
            for k, v in given.items()
            if v is not None
        }
        task = apply_overrides(task, overrides, "task")
        start = time.perf_counter()
        _, hit, accuracy = fk_network.load_or_train(model, task, progress=progress, retrain=retrain)
        if progress is not None and hasattr(progress, "close"):
            progress.close()
        result = {
            "cache_file": str(fk_network.cache_file(model, fk_network.training_settings(task, model))),
            "cache_hit": hit,
            **accuracy,
        }
        elapsed = time.perf_counter() - start
        lines = (
            ("network", f"{result['cache_file']} ({'cached' if hit else 'trained'}, {elapsed:.1f} s)"),
            ("held-out poses", str(result["held_out_poses"])),
            ("position RMS / max",
             f"{result['position_rms_m'] * 1e3:.3f} / {result['position_max_m'] * 1e3:.3f} mm"),
            ("orientation RMS / max", f"{math.degrees(result['orientation_rms_rad']):.4f} / "
             f"{math.degrees(result['orientation_max_rad']):.4f} deg"),
        )  # fmt: skip
        return AnalysisReport(result, lines)


class StiffnessAnalysis:
    """``cablesim stiffness``: the platform's stiffness K = K_cables + K_geometric at a pose, the
    winches locked, with the tensions that hold it there, its six natural frequencies, and the
    lowest one over the workspace grid at the pose's orientation
    (:mod:`cablesim.robots.cable.stiffness`)."""

    name = "stiffness"
    help = "the platform's stiffness matrix and natural frequencies at a pose and over the workspace"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--pose", type=_floats(6), metavar="X,Y,Z,R,P,Y",
            help="the pose (m, rad; default: the task's initial pose, or the robot's start, level)",
        )  # fmt: skip
        parser.add_argument(
            "--resolution", type=int, default=12, metavar="M", help="M x M x M grid cells (12)"
        )
        parser.add_argument("--out", required=True, help="output folder (stiffness.json and a figure)")

    def options(self, args: argparse.Namespace) -> dict[str, Any]:
        return {"pose": args.pose, "resolution": args.resolution, "out": args.out}

    def run(
        self, scenario: Scenario, task, model, *, pose=None, resolution: int = 12, out: str
    ) -> AnalysisReport:
        import json

        from cablesim.outputs import check_dir
        from cablesim.robots.cable import stiffness
        from cablesim.robots.cable import workspace as ws
        from cablesim.robots.cable.dynamics import CableRobotDynamics
        from cablesim.robots.cable.reference import initial_pose

        dyn = CableRobotDynamics.from_model(model)
        at = np.asarray(initial_pose(task, model) if pose is None else pose, dtype=float)
        ws.check_orientation(at[3:])
        tensions = stiffness.held_tensions(dyn, at)
        if tensions is None:
            raise SettingsError(
                f"--pose {','.join(f'{v:g}' for v in at)}: no bounded tensions hold the platform there"
            )
        k, cables, geometric = stiffness.stiffness_matrix(dyn, at, tensions)
        freqs = stiffness.natural_frequencies(dyn, at, k)
        grid, _ = ws.compute(model, tuple(at[3:]), np.zeros(6), resolution)
        lowest = stiffness.lowest_frequency_grid(dyn, grid, at[3:])
        folder = check_dir(Path(out), "--out")
        figure = stiffness.figure(folder, grid, lowest, at)
        finite = np.isfinite(lowest)
        where = grid.points()[finite][int(np.argmin(lowest[finite]))] if finite.any() else None
        summary = {
            "pose": at.tolist(),
            "tensions_N": tensions.tolist(),
            "stiffness": k.tolist(),
            "stiffness_cables": cables.tolist(),
            "stiffness_geometric": geometric.tolist(),
            "natural_frequencies_hz": freqs.tolist(),
            "grid_lowest_frequency_hz": np.where(finite, lowest, -1.0).tolist(),
            "grid_axes_m": [a.tolist() for a in grid.axes],
            "lowest_over_grid_hz": float(lowest[finite].min()) if finite.any() else None,
            "lowest_over_grid_at_m": None if where is None else where.tolist(),
            "figures": [str(figure)],
        }
        (folder / "stiffness.json").write_text(json.dumps(summary, indent=1))
        lines = [
            ("pose", ", ".join(f"{v:.3f}" for v in at)),
            ("natural frequencies", ", ".join(f"{f:.1f}" for f in freqs) + " Hz"),
            (
                "K_geometric / K_cables",
                f"{np.abs(geometric).max() / np.abs(cables).max():.2e} (largest entries)",
            ),
        ]
        if where is not None:
            place = f"({where[0]:.2f}, {where[1]:.2f}, {where[2]:.2f}) m"
            lines.append(("lowest over the grid", f"{summary['lowest_over_grid_hz']:.1f} Hz at {place}"))
        lines.append(("written", f"{folder / 'stiffness.json'}, {figure}"))
        return AnalysisReport(summary, tuple(lines))


class ImportCaspr:
    """``cablesim import-caspr BODIES.xml CABLES.xml -o ROBOT.toml``: a CASPR single-link model
    as a robot description (:mod:`cablesim.robots.cable.caspr`), validated, for
    ``--set plant.robot=ROBOT.toml``."""

    name = "import-caspr"
    help = "convert a CASPR model (bodies and cables XML) into a cable robot description (TOML)"
    scenario_argument = False  # its positionals are the two files

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("bodies", help="CASPR bodies file (one SPATIAL_EULER_XYZ link)")
        parser.add_argument("cables", help="CASPR cables file (its default set of cable_ideal)")
        parser.add_argument(
            "-o", "--out", required=True, metavar="ROBOT.toml", help="the description to write"
        )

    def options(self, args: argparse.Namespace) -> dict[str, Any]:
        return {"bodies": args.bodies, "cables": args.cables, "out": args.out}

    def run(self, scenario: Scenario, task, model, *, bodies: str, cables: str, out: str) -> AnalysisReport:
        from cablesim.errors import OutputError
        from cablesim.robots.cable.caspr import import_caspr

        desc = import_caspr(bodies, cables)
        path = Path(out)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(desc.to_toml())
        except OSError as exc:
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        lines = (
            ("robot", f"{desc.name}: {desc.n_cables} cables, {desc.mass:g} kg"),
            ("written", str(path)),
            ("use it", f"cablesim run cable-tour --set plant.robot={path}"),
        )
        return AnalysisReport({"description": str(path), "cables": desc.n_cables, "name": desc.name}, lines)


ANALYSES: tuple[Analysis, ...] = (WorkspaceAnalysis(), FkTraining(), StiffnessAnalysis(), ImportCaspr())
