import os

import pytest

from cablesim.blas_threads import prefer_one_blas_thread

os.environ.setdefault("MUJOCO_GL", "egl")
prefer_one_blas_thread()  # as `cablesim run` and sweep workers: results equal to the last bit


@pytest.fixture(autouse=True)
def _in_a_temporary_directory(tmp_path, monkeypatch):
    """Every test runs in its own working directory, so nothing lands in the tree (MuJoCo
    writes MUJOCO_LOG.TXT into the working directory on a warning)."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Tests never read or write the user's cache folder (trained networks and the like)."""
    os.environ["CABLESIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
