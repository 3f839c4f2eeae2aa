"""``cablesim list``: the installed scenarios, controllers and robots' own commands."""

from __future__ import annotations

NAME = "list"


def add_parser(sub) -> None:
    sub.add_parser(NAME, help="name the scenarios and controllers")


def execute(args) -> int:
    from cablesim import api

    print("scenarios:")
    for sc in api.scenarios().values():
        where = f"[{sc.robot}, {sc.duration:g} s, default {sc.default_controller}]"
        print(f"  {sc.name:24s} {where} {sc.description}")
    print("controllers:")
    for name, robot in api.controllers().items():
        print(f"  {name:24s} [{robot}]")
    return 0
