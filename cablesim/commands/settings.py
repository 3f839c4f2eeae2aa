"""``cablesim settings SCENARIO``: every ``--set`` key of a scenario's run."""

from __future__ import annotations

from cablesim.commands.common import scenario_arguments

NAME = "settings"


def add_parser(sub) -> None:
    parser = sub.add_parser(NAME, help="list every --set key of a scenario's run")
    scenario_arguments(parser)


def execute(args) -> int:
    from cablesim import api

    listing = api.settings(args.scenario, args.controller)
    print(f"scenario {listing['scenario']}, robot {listing['robot']}, controller {listing['controller']}")
    print(f"{'key':32s} {'value':>20s}  {'unit':10s} {'allowed':28s} meaning")
    for row in listing["rows"]:
        cells = (
            f"{row['key']:32s}",
            f"{row['value']:>20s} ",
            f"{row['unit']:10s}",
            f"{row['allowed']:28s}",
        )
        print(" ".join(cells), row["meaning"])
    return 0
