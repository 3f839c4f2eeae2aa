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


@pytest.fixture(scope="module")
def site(tmp_path_factory):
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


def test_every_command_scenario_and_controller_has_its_place(site):
    everything = "\n".join(site.values())
    for command in ("list", "run", "plot", "settings", "workspace", "sweep", "robustness", "train-fk"):
        assert f"usage: cablesim {command}" in site["cli/index.html"], command
    listing = cli("list")
    names = re.findall(r"^  (\S+)\s+\[", listing, re.M)
    assert {"cable-seed", "brachiation-traverse", "iol-lmpc", "swing-rti", "nmpc"} <= set(names)
    for name in names:
        assert f"<code>{name}</code>" in everything, name
    for page in ("cable-controllers", "brachiation-nmpc", "swing-rti"):
        assert f"{page}/index.html" in site


def test_the_settings_tables_equal_cablesim_settings_for_every_scenario(site):
    page = site["settings/index.html"]
    for scenario in cablesim.scenarios():
        section = page.split(f'id="{scenario}"', 1)[1].split("<h2", 1)[0]
        keys = [line.split()[0] for line in cli("settings", scenario).splitlines()[2:]]
        rows = cablesim.settings(scenario)["rows"]  # what `cablesim settings` prints, as data
        assert keys and [row["key"] for row in rows] == keys
        for row in rows:
            key, value = row["key"], row["value"]
            cell = f"<td><code>{value}</code></td>" if value else "<td></td>"
            assert f"<td><code>{key}</code></td>\n{cell}" in section, (scenario, key, value)
