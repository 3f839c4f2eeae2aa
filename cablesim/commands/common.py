"""What the commands share: the parser with one-line errors, the argument types, the exit
statuses, ``--set`` and the backend options, and the report and progress printing."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_UNHEALTHY = 3


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), exit status 2."""

    def error(self, message: str):
        sys.stderr.write(f"cablesim: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def seed_number(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text} is not in [0, 2^32)")
    return value


def port(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a port in [1, 65535]")
    return value


def scenario_arguments(parser, duration_help: str | None = None) -> None:
    """The scenario, ``--controller`` and (given its help) ``--duration`` of a command that runs one."""
    parser.add_argument("scenario")
    parser.add_argument("--controller", help="controller plugin (default: the scenario's)")
    if duration_help is not None:
        parser.add_argument("--duration", type=finite, help=duration_help)


def set_option(parser, help: str) -> None:
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE", help=help)


def backend_options(parser) -> None:
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="parallel runs (the CPU count)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local process pool, or Ray tasks (pip install 'cablesim[ray]')",
    )
    parser.add_argument("--address", help="with --backend ray: a running cluster, e.g. 127.0.0.1:6379")


def settings(items: list[str]) -> dict[str, str]:
    """``--set KEY=VALUE`` items as the API's ``{"section.key": value}``; a malformed one is
    refused with the setting parser's words."""
    from cablesim.setting_fields import split_assignments

    split_assignments(items)
    return dict(item.split("=", 1) for item in items)


def print_report(report) -> None:
    for label, text in report.lines:
        print(f"  {label:28s} {text}")


class TrainingBar:
    """Training progress on stderr: iterations done, loss, ETA (redrawn on a terminal; one line
    per tenth of the iterations otherwise, for logs)."""

    def __init__(self):
        self.start = time.perf_counter()
        self.shown = False
        self.tty = sys.stderr.isatty()
        self.next_tenth = 1

    def __call__(self, done: int, total: int, loss: float) -> None:
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (total - done) / done if done else float("inf")
        from cablesim.sinks.progress import bar

        text = f"{bar(done / total)} {done}/{total} iterations  loss {loss:.3e}  ETA {eta:6.1f} s"
        if self.tty:
            sys.stderr.write(f"\r{text} ")
            self.shown = True
        elif done * 10 >= self.next_tenth * total:
            sys.stderr.write(text + "\n")
            self.next_tenth = done * 10 // total + 1
        sys.stderr.flush()

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
