"""Where a benchmark's Markdown table goes: ``OUT/NAME.md`` beside its JSON, and
``docs/benchmarks/NAME.md``, which the docs' benchmarks page includes; its figure, made from the
same results, goes to ``OUT/NAME.png`` and ``docs/images/benchmarks/NAME.png``. Each file opens with the
command that made it, the date, the machine (CPU model, cores) and the versions of cablesim,
MuJoCo and the solvers, so a table never stands apart from where it was measured."""

from __future__ import annotations

import datetime
import os
import platform
import shlex
import sys
from importlib import metadata
from pathlib import Path

DOCS_TABLES = Path(__file__).resolve().parents[1] / "docs" / "benchmarks"
DOCS_FIGURES = Path(__file__).resolve().parents[1] / "docs" / "images" / "benchmarks"
PACKAGES = ("mujoco", "numpy", "scipy", "osqp", "daqp", "casadi")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def without_out(args: list[str]) -> list[str]:
    """The arguments less ``--out FOLDER`` (where the files went does not shape the figures)."""
    kept, skip = [], False
    for arg in args:
        if skip:
            skip = False
        elif arg == "--out":
            skip = True
        elif not arg.startswith("--out="):
            kept.append(arg)
    return kept


def provenance(extra_packages: tuple[str, ...] = ()) -> list[str]:
    """The lines that open a table: command, date, machine, versions."""
    import cablesim

    versions = [f"cablesim {cablesim.__version__}"]
    for name in PACKAGES + extra_packages:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{name} (not installed)")
    command = shlex.join(["python", f"scripts/{Path(sys.argv[0]).name}", *without_out(sys.argv[1:])])
    return [
        f"`{command}` on {datetime.date.today().isoformat()}: {cpu_model()}, "
        f"{os.cpu_count()} cores, {platform.system()} {platform.machine()}, "
        f"Python {platform.python_version()}; {', '.join(versions)}.",
        "",
    ]


def write_table(name: str, lines: list[str], out: Path, extra_packages: tuple[str, ...] = ()) -> str:
    """Write the table (with its provenance) to ``out/NAME.md`` and ``docs/benchmarks/NAME.md``;
    return the text."""
    text = "\n".join(provenance(extra_packages) + lines) + "\n"
    for folder in (Path(out), DOCS_TABLES):
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{name}.md").write_text(text)
    return text


def write_figure(name: str, figure, out: Path) -> Path:
    """Save the matplotlib ``figure`` as ``out/NAME.png`` and ``docs/images/benchmarks/NAME.png``
    (shown beside the table on the docs' benchmarks page); return the docs copy."""
    import matplotlib.pyplot as plt

    for folder in (Path(out), DOCS_FIGURES):
        folder.mkdir(parents=True, exist_ok=True)
        figure.savefig(folder / f"{name}.png", dpi=110)
    plt.close(figure)
    return DOCS_FIGURES / f"{name}.png"
