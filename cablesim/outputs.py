"""Where a run's results go, checked before the run and written so that none is ever lost.

Policy (docs/reliability.md, "Outputs"):

* every output path is checked before the simulation starts: a folder must be creatable and
  writable, a file's folder too, and a file path must not be a folder;
* a run writes into a staging folder beside ``--out`` and, when it ends, the staging folder
  replaces ``--out`` as a whole (trace, metrics, figures: never a mix of two runs);
* a run that failed (an error, an interrupt, or health ``failed``) never replaces a good earlier
  run in ``--out``: it goes to ``OUT.failed`` instead, unless ``--force``;
* single files (``--video``, ``--rerun``) are written under a temporary name and renamed when
  complete; one inside ``--out`` is written in the staging folder and moves with the run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from cablesim.errors import OutputError

RUN_FILES = ("trace.npz", "metrics.json")


def check_dir(path: Path, what: str) -> Path:
    """Create ``path`` if needed and prove it writable; OutputError otherwise."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".cablesim-write-test-"):
            pass
    except OSError as exc:
        raise OutputError(f"{what} {path} cannot be written: {exc.strerror or exc}") from None
    return path


def check_file(path: Path, what: str) -> Path:
    """A file that can be created at ``path`` (its folder is created now)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {path} is a folder, not a file")
    check_dir(path.parent, f"the folder of {what}")
    return path


def temporary_name(path: Path) -> Path:
    """Where a file is written before its rename into ``path`` (same folder, same suffix)."""
    return path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")


def is_good_run(folder: Path) -> bool:
    """A run folder whose metrics say it completed and is not unhealthy."""
    try:
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        return False
    health = metrics.get("health") or {}
    return bool(metrics.get("completed")) and health.get("status") != "failed"


def is_run_folder(folder: Path) -> bool:
    return any((folder / name).exists() for name in RUN_FILES)


class RunFolder:
    """The staging folder of one run and its final place."""

    def __init__(self, out: Path, force: bool = False):
        self.out = Path(out)
        self.force = force
        if self.out.exists() and not self.out.is_dir():
            raise OutputError(f"--out {self.out} exists and is not a folder")
        if self.out.is_dir() and any(self.out.iterdir()) and not is_run_folder(self.out) and not force:
            raise OutputError(
                f"--out {self.out} holds files that are not a cablesim run; choose another "
                "folder or pass --force to replace it"
            )
        check_dir(self.out.parent, "the folder of --out")
        self.staging = check_dir(self.out.with_name(f".{self.out.name}.partial-{os.getpid()}"), "--out")

    def place(self, path: Path) -> Path:
        """Where to write an output file: a file inside ``--out`` goes to the staging folder, so
        that it moves with the run."""
        path = Path(path)
        try:
            relative = path.resolve().relative_to(self.out.resolve())
        except ValueError:
            return path
        target = self.staging / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def commit(self, good: bool) -> Path:
        """Move the staging folder to its place; return where the run now is."""
        target = self.out
        if not good and not self.force and is_good_run(self.out):
            target = self.out.with_name(self.out.name + ".failed")
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        if target.exists():
            target.rename(old)
        self.staging.rename(target)
        if old.exists():
            shutil.rmtree(old, ignore_errors=True)
        return target

    def discard(self) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)
