"""The user cache folder: slow, reusable results (trained FK weights, planned swings), each keyed
by a hash of what shapes it, so a changed model or setting never reads a stale entry.

Where: ``$CABLESIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/cablesim``, else
``~/.cache/cablesim``. Everything in it is safe to delete (``rm -rf`` the folder): a missing
entry is recomputed once, with a message. An entry that cannot be read (truncated, or written
under another key) is deleted with one warning line and rebuilt once (:func:`discard`).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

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


KEY_FIELD = "cache_key"  # every .npz entry holds the key it was written under


def discard(path: Path, reason: str) -> None:
    """Delete an unreadable entry, with one warning line; the caller rebuilds it."""
    print(f"cablesim: warning: cache entry {path} is unreadable ({reason}); rebuilding it", file=sys.stderr)
    try:
        path.unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot delete the unreadable cache entry {path}: {exc}") from exc


def load_arrays(path: Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray] | None:
    """The arrays of an ``.npz`` entry, or None when there is none. An entry that cannot be read,
    lacks one of the ``required`` arrays, or was written under another key than its file name is
    :func:`discard`-ed and None returned."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as saved:
            arrays = {k: saved[k] for k in saved.files}
    except Exception as exc:  # zipfile, zlib, numpy format and OS errors alike: any unreadable entry
        discard(path, f"{type(exc).__name__}: {exc}")
        return None
    stored = str(arrays.pop(KEY_FIELD, ""))
    if stored != path.stem:
        discard(path, f"written under key {stored or 'none'!r}")
        return None
    missing = [k for k in required if k not in arrays]
    if missing:
        discard(path, f"no array {missing[0]!r}")
        return None
    return arrays


def save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an ``.npz`` entry (with its key) under a temporary name and rename it: a reader never
    sees half a file, and two writers of the same key leave one whole entry."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
        with os.fdopen(fd, "wb") as handle:
            entries: dict[str, Any] = {**arrays, KEY_FIELD: np.array(path.stem)}
            np.savez(handle, **entries)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"cannot write the cache entry {path}: {exc}") from exc
