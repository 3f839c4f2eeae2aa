"""A robot's own commands (``cablesim workspace``, ``cablesim train-fk``, ...): one subcommand
per analysis the installed robots offer, its options the analysis's own."""

from __future__ import annotations

from cablesim.commands.common import print_report, set_option, settings


def add_parsers(sub) -> dict:
    """A subcommand for each installed analysis; name -> analysis."""
    from cablesim import api

    offered = api.analyses()
    for name, analysis in offered.items():
        parser = sub.add_parser(name, help=analysis.help)
        if getattr(analysis, "scenario_argument", True):
            parser.add_argument(
                "scenario", nargs="?", help="a scenario of a robot with this command (default: the first)"
            )
            set_option(parser, "override a task setting (e.g. task.umax=50)")
        analysis.add_arguments(parser)
    return offered


def execute(args) -> int:
    from cablesim import api

    scenario, _, analysis = api.analysis_scenario(getattr(args, "scenario", None), args.command)
    sets = settings(getattr(args, "sets", None) or [])
    report = api.analyze(args.command, scenario.name, settings=sets, **analysis.options(args))
    print_report(report)
    return 0
