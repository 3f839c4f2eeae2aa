"""``cablesim plot RUN_DIR``: the figures of a run folder, or one of its robot's figure sets."""

from __future__ import annotations

NAME = "plot"


def add_parser(sub) -> None:
    parser = sub.add_parser(NAME, help="write the figures of a run folder as PNGs")
    parser.add_argument("run_dir", help="a folder with trace.npz and metrics.json")
    parser.add_argument("--out", default=None, help="figure folder (default: RUN_DIR/figures)")
    parser.add_argument(
        "--figures",
        metavar="SET",
        help="one of the robot's named figure sets instead (brachiation: paper, paper 001 Figs. 3-9)",
    )


def execute(args) -> int:
    from cablesim import api

    for path in api.plot(args.run_dir, args.out, args.figures):
        print(path)
    return 0
