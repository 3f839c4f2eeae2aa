"""The documentation site: it builds with ``mkdocs build --strict`` and holds every command,
scenario, controller and setting, its settings tables equal to ``cablesim settings``."""

import html
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import cablesim

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("mkdocs", reason="the docs extra is not installed (pip install '.[docs]')")
pytest.importorskip("material", reason="the docs extra is not installed (pip install '.[docs]')")
sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_helpers import need_katex  # noqa: E402


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    need_katex()
    out = tmp_path_factory.mktemp("site")
    mkdocs = shutil.which("mkdocs", path=str(Path(sys.executable).parent)) or "mkdocs"
    built = subprocess.run(
        [mkdocs, "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"), "-d", str(out)],
        capture_output=True, text=True, timeout=600, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert built.returncode == 0, built.stderr[-3000:]
    return {p.relative_to(out).as_posix(): html.unescape(p.read_text()) for p in out.rglob("*.html")}


def cli(*args):
    done = subprocess.run([sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


def commands():
    from cablesim.commands import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    return list(sub.choices)


def test_every_command_scenario_and_controller_has_its_place(site):
    everything = "\n".join(site.values())
    shipped = {"list", "run", "plot", "settings", "workspace", "sweep", "robustness", "train-fk"}
    assert shipped <= set(commands())
    for command in commands():
        assert f"usage: cablesim {command}" in site[f"commands/{command}/index.html"], command
    listing = cli("list")
    names = re.findall(r"^  (\S+)\s+\[", listing, re.M)
    assert {"cable-seed", "brachiation-traverse", "iol-lmpc", "swing-rti", "nmpc"} <= set(names)
    for name in names:
        assert f"<code>{name}</code>" in everything, name
    for scenario in cablesim.scenarios():
        assert f"<td><code>{scenario}</code></td>" in site["cli/index.html"], scenario
    for page in ("robots/cable", "robots/brachiation", "trace"):
        assert f"{page}/index.html" in site


def rows_in(section: str, rows, prefix: str = "") -> None:
    """Every row in the table ``section``, its key shown without ``prefix`` (the controller
    pages name it in the column's head)."""
    for row in rows:
        key, value = row["key"].removeprefix(prefix), row["value"]
        cell = f"<td><code>{value}</code></td>" if value else "<td></td>"
        assert f"<td><code>{key}</code></td>\n{cell}" in section, (key, value)


def test_the_settings_tables_equal_cablesim_settings_for_every_scenario(site):
    page = site["settings/index.html"]
    for scenario in cablesim.scenarios():
        section = page.split(f'id="{scenario}"', 1)[1].split("<h2", 1)[0]
        keys = [line.split()[0] for line in cli("settings", scenario).splitlines()[2:]]
        rows = cablesim.settings(scenario)["rows"]  # what `cablesim settings` prints, as data
        assert keys and [row["key"] for row in rows] == keys
        rows_in(section, rows)


def shipped_controllers() -> dict[str, str]:
    """The installed controllers (entry points), not those a test registered in this process."""
    from importlib.metadata import entry_points

    names = {e.name for e in entry_points(group="cablesim.controllers")}
    return {name: robot for name, robot in cablesim.controllers().items() if name in names}


def test_every_controller_has_a_page_with_its_settings(site):
    for controller, robot in shipped_controllers().items():
        page = site[f"controllers/{controller}/index.html"]
        for scenario, s in cablesim.scenarios().items():
            if s.robot != robot:
                continue
            assert f"<code>{scenario}</code>" in page, (controller, scenario)
            rows = cablesim.settings(scenario, controller)["rows"]
            rows = [r for r in rows if r["section"] == "controller"]
            table = page.split(f"<code>cablesim settings {scenario} --controller {controller}</code>):", 1)
            if len(table) == 2:  # this scenario heads its table; others share an identical one
                section = table[1].split("</table>", 1)[0]
                assert not rows or "key (controller.…)" in section, (controller, scenario)
                rows_in(section, rows, "controller.")


def test_every_benchmark_writes_the_table_the_benchmarks_page_shows(site):
    page = site["benchmarks/index.html"]
    scripts = sorted(p.stem for p in (ROOT / "scripts").glob("bench_*.py") if p.stem != "bench_report")
    assert len(scripts) >= 7
    for name in scripts:
        table = (ROOT / "docs" / "benchmarks" / f"{name}.md").read_text()
        first = table.splitlines()[0]
        assert f"python scripts/{name}.py" in first and "cores" in first, name
        for package in ("cablesim", "mujoco", "osqp", "daqp", "casadi"):
            assert f"{package} " in first, (name, package)
        assert f'write_table("{name}"' in (ROOT / "scripts" / f"{name}.py").read_text(), name
        assert re.search(r"\d{4}-\d{2}-\d{2}", first), name
        assert html.unescape(first.split(": ", 1)[1].split(";")[0]) in page, name


def test_no_page_speaks_of_how_the_project_was_made(site):
    for path, text in site.items():
        body = re.sub(r"<[^>]+>", " ", text)
        for word in ("issue", "session", "ticket"):
            assert not re.search(rf"\b{word}s?\b", body, re.I), (path, word)
