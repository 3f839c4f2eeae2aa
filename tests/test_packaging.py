"""Packaging: every package of the tree is listed for setuptools, and the wheel holds the top
level's MJCF files (as the package cablesim.models) and runs every scenario from them."""

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def tree_packages() -> set[str]:
    found = {"cablesim.models"}  # models/ is installed under this name
    for top in ("cablesim", "controllers"):
        for init in (ROOT / top).rglob("__init__.py"):
            found.add(".".join(init.parent.relative_to(ROOT).parts))
    return found


def test_every_package_of_the_tree_is_listed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(config["packages"]) == tree_packages()
    assert config["package-dir"] == {"cablesim.models": "models"}
    assert sorted(p.name for p in (ROOT / "models").glob("*.xml")) == [
        "brachiation.xml",
        "brachiation_paper.xml",
    ]
    assert sorted(p.name for p in (ROOT / "models").glob("*.toml")) == [
        "cable_cogiro.toml", "cable_ipanema2.toml", "cable_robocrane.toml", "cable_seed.toml",
    ]  # fmt: skip


EVERY_SCENARIO = Path(__file__).parent / "every_scenario.py"


@pytest.mark.slow
def test_the_wheel_holds_the_models_and_runs_every_scenario(tmp_path):
    source = tmp_path / "source"
    shutil.copytree(
        ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv*", "runs", "build", "*.egg-info")
    )
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
         str(tmp_path / "dist"), str(source)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("cablesim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {
        "cablesim/models/cable_seed.toml",
        "cablesim/models/cable_ipanema2.toml",
        "cablesim/models/brachiation.xml",
        "cablesim/models/brachiation_paper.xml",
    } <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    for package in tree_packages():
        assert package.replace(".", "/") + "/__init__.py" in names, package
    site = tmp_path / "site"
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert installed.returncode == 0, installed.stderr[-2000:]
    env = dict(os.environ, PYTHONPATH=str(site))
    ran = subprocess.run(
        [sys.executable, str(EVERY_SCENARIO), str(site)], capture_output=True, text=True, env=env,
        cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert ran.returncode == 0, ran.stderr[-3000:]
    assert len(ran.stdout.splitlines()) >= 5 and all(line.endswith(" 1") for line in ran.stdout.splitlines())
