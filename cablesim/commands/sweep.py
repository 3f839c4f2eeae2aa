"""``cablesim sweep SCENARIO --vary KEY=SPEC``: a grid of settings and seeds, one row per run."""

from __future__ import annotations

from pathlib import Path

from cablesim.commands.common import backend_options, scenario_arguments, set_option, settings

NAME = "sweep"


def add_parser(sub) -> None:
    sw = sub.add_parser(NAME, help="run a scenario over a grid of settings and seeds; one table row per run")
    scenario_arguments(sw, "simulated seconds of each run (default: the scenario's)")
    sw.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        required=True,
        help="a list 8,10,12; a range LOW:HIGH:COUNT or log:LOW:HIGH:COUNT; a draw "
        "uniform:LOW:HIGH or loguniform:LOW:HIGH (with --samples)",
    )
    set_option(sw, "a fixed setting of every run")
    sw.add_argument("--samples", type=int, help="random draws of the uniform / loguniform keys")
    sw.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per case (1)")
    backend_options(sw)
    sw.add_argument("--keep-traces", action="store_true", help="keep each run's trace in OUT/traces/RUN_ID")
    sw.add_argument("--out", required=True, help="output folder; rerunning the same command resumes it")


def execute(args) -> int:
    from cablesim import api
    from cablesim.outputs import check_dir
    from cablesim.sweeps.specs import parse_vary

    check_dir(Path(args.out), "--out")
    vary = {}
    for text in args.vary:
        spec = parse_vary(text)  # checked here: the CLI's words for a bad spec
        vary[spec.key] = text.split("=", 1)[1]
    result = api.sweep(
        args.scenario, vary=vary, out=args.out, controller=args.controller, duration=args.duration,
        settings=settings(args.sets), seeds=args.seeds, samples=args.samples,
        keep_traces=args.keep_traces, backend=args.backend, workers=args.workers, address=args.address,
    )  # fmt: skip
    print_sweep(result.summary, Path(args.out), result.figures)
    return 0


def print_sweep(summary: dict, out: Path, figures: list[Path]) -> None:
    eff = summary["parallel_efficiency"]
    print(f"  {'runs':28s} {summary['runs']} ({summary['ran_now']} now, {summary['failed']} failed)")
    print(f"  {'backend':28s} {summary['backend']}, {summary['workers']} workers")
    print(f"  {'wall time':28s} {summary['wall_s']:.1f} s (the runs' own: {summary['run_wall_sum_s']:.1f} s)")
    if eff is not None:
        print(f"  {'parallel efficiency':28s} {eff * 100:.0f} %")
    print(f"  {'written':28s} {', '.join(summary['tables'])}, {out / 'sweep.json'}")
    if figures:
        print(f"  {'figures':28s} {', '.join(str(p) for p in figures)}")
