"""One figure per controller for its docs page, from a real run of its default scenario
(``cablesim run``, then ``cablesim plot``), written to ``OUT/NAME.png`` (default
``docs/images/controllers``):

    python scripts/controller_figures.py [--out docs/images/controllers] [--only NAME ...]

Each page quotes the command that made its figure (``COMMANDS`` below)."""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

# controller -> (scenario, duration in s or None for the scenario's, the figure of `cablesim plot`)
FIGURES = {
    "iol-lmpc": ("cable-seed", None, "fig4_pose.png"),
    "iol-pd": ("cable-seed", None, "fig4_pose.png"),
    "ctc-tdqp": ("cable-seed", None, "fig4_pose.png"),
    "hold": ("cable-seed", None, "fig5_tensions.png"),
    "nmpc": ("brachiation-sim1", None, "hand_path.png"),
    "swing-rti": ("brachiation-traverse", 20.0, "hand_path.png"),
    "swing-line": ("brachiation-line", None, "hand_path.png"),
    "zero": ("brachiation-traverse", 10.0, "joint_angles.png"),
}


def command(controller: str) -> str:
    """The command line that makes the run behind a controller's figure."""
    scenario, duration, _ = FIGURES[controller]
    extra = f" --duration {duration:g}" if duration is not None else ""
    return f"cablesim run {scenario} --controller {controller}{extra} --out RUN && cablesim plot RUN"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images/controllers"))
    parser.add_argument("--only", nargs="+", choices=sorted(FIGURES), help="these controllers only")
    args = parser.parse_args(argv)
    import cablesim

    args.out.mkdir(parents=True, exist_ok=True)
    for controller in args.only or FIGURES:
        scenario, duration, figure = FIGURES[controller]
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = Path(tmp) / "run"
            cablesim.run(scenario, controller=controller, duration=duration, out=run_dir)
            written = {path.name: path for path in cablesim.plot(run_dir)}
            shutil.copyfile(written[figure], args.out / f"{controller}.png")
        print(f"{args.out / f'{controller}.png'}: {command(controller)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
