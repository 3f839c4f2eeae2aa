import hashlib
import os
import platform
from pathlib import Path

import pytest

from cablesim.blas_threads import prefer_one_blas_thread

os.environ.setdefault("MUJOCO_GL", "egl")
prefer_one_blas_thread()  # as `cablesim run` and sweep workers: results equal to the last bit


def _test_cache_dir() -> Path:
    """The tests' own persistent cache (never the user's): planned swings, generated code, trained
    networks built by one test run are read by the next. Its folder is keyed by the versions of
    what builds its entries, and every entry is keyed by a hash of what shapes it, so a changed
    model, setting or source is never read stale. ``CABLESIM_TEST_CACHE_DIR`` moves it."""
    import casadi
    import mujoco
    import numpy

    import cablesim

    versions = (cablesim.__version__, mujoco.__version__, casadi.__version__, numpy.__version__,
                platform.python_version(), platform.machine())  # fmt: skip
    key = hashlib.sha256(repr(versions).encode()).hexdigest()[:12]
    base = os.environ.get("CABLESIM_TEST_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "cablesim-tests"
    )
    return Path(base) / key


@pytest.fixture(autouse=True)
def _in_a_temporary_directory(tmp_path, monkeypatch):
    """Every test runs in its own working directory, so nothing lands in the tree (MuJoCo
    writes MUJOCO_LOG.TXT into the working directory on a warning)."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(autouse=True, scope="session")
def _test_cache():
    """Tests never read or write the user's cache folder: they share their own (above)."""
    os.environ["CABLESIM_CACHE_DIR"] = str(_test_cache_dir())


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder of this test's own, for a test of the cache itself (what it builds,
    what it heals), so that the shared one is neither read nor damaged."""
    folder = tmp_path / "fresh-cache"
    monkeypatch.setenv("CABLESIM_CACHE_DIR", str(folder))
    return folder


@pytest.fixture
def cablesim_cli(capsys):
    """``cablesim_cli(*args)``: the command line's ``main(argv)`` in this process, as a finished
    process (``returncode``, ``stdout``, ``stderr``); one subprocess test per command checks the
    real entry point."""
    from types import SimpleNamespace

    from cablesim.cli import main

    def call(*args: str) -> SimpleNamespace:
        capsys.readouterr()
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code
        out, err = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)

    return call


@pytest.fixture(scope="session")
def nominal_cable_seed():
    """The paper's cable-seed run with every default, run once for the tests that compare
    against it (``cablesim.run``: its metrics and trace)."""
    import cablesim

    return cablesim.run("cable-seed")
