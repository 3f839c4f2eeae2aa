"""The user cache folder: slow, reusable results (trained FK weights, planned swings), each keyed
by a hash of what shapes it, so a changed model or setting never reads a stale entry.

Where: ``$CABLESIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/cablesim``, else
``~/.cache/cablesim``. Everything in it is safe to delete (``rm -rf`` the folder): a missing
entry is recomputed once, with a message.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import OutputError


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    explicit = os.environ.get("CABLESIM_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cablesim"


def model_hash(model: mujoco.MjModel) -> str:
    """SHA-256 of the compiled model's binary form: any change of a parameter changes it."""
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()


def cache_key(*parts: object) -> str:
    """A short key from JSON-serializable parts (hashes, settings dicts, versions)."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cache_path(kind: str, key: str, suffix: str) -> Path:
    """Where the entry ``key`` of ``kind`` (e.g. "fk-network") lives."""
    return cache_dir() / kind / f"{key}{suffix}"


def save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an ``.npz`` entry under a temporary name and rename it: a reader never sees half a
    file, and two writers of the same key leave one whole entry."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **arrays)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"cannot write the cache entry {path}: {exc}") from exc
