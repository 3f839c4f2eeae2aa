"""``cablesim robustness SCENARIO``: controllers scored on the robot's battery of disturbances."""

from __future__ import annotations

from pathlib import Path

from cablesim.commands.common import backend_options, finite, set_option, settings

NAME = "robustness"


def add_parser(sub) -> None:
    rb = sub.add_parser(NAME, help="score controllers on a fixed battery of disturbances")
    rb.add_argument("scenario")
    rb.add_argument(
        "--controller",
        dest="controllers",
        action="append",
        default=None,
        metavar="NAME",
        help="a controller to score (repeatable; default: the robot's set)",
    )
    rb.add_argument("--duration", type=finite, help="simulated seconds of each run (default: the robot's)")
    rb.add_argument("--seeds", type=int, default=2, help="seeds per case (2)")
    rb.add_argument("--categories", help="comma-separated subset of the battery's categories")
    rb.add_argument(
        "--levels",
        type=int,
        help="sweep each category from its nominal value to its largest at this many levels "
        "(2 to 101; the protocol's 21) and score the mean success over them",
    )
    set_option(
        rb, "a setting for every run, under each case's own (repeatable), e.g. plant.compute_latency=measured"
    )
    backend_options(rb)
    rb.add_argument("--out", required=True, help="output folder; rerunning the same command resumes it")


def execute(args) -> int:
    from cablesim import api

    categories = [c.strip() for c in args.categories.split(",")] if args.categories else None
    result = api.robustness(
        args.scenario, out=args.out, controllers=args.controllers, seeds=args.seeds, duration=args.duration,
        categories=categories, backend=args.backend, workers=args.workers, address=args.address,
        levels=args.levels, settings=settings(args.sets),
    )  # fmt: skip
    out = Path(args.out)
    print((out / "robustness.md").read_text(), end="")
    print(f"  {'written':28s} {out / 'robustness.json'}, {out / 'robustness.md'}, {result['figure']}")
    return 0
