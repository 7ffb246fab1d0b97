"""Checkpoints: the full simulation state in one compressed ``.npz``.

Arrays and scalars go in as npz members; ``meta`` (case, step, time,
version, ...) is stored as a JSON string so it loads without pickle.
Files are written atomically, so the newest checkpoint is always complete.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .atomic import atomic_open

__all__ = ["save_checkpoint", "load_checkpoint", "write_checkpoint", "checkpoint_path",
           "list_checkpoints", "latest_checkpoint", "prune_checkpoints", "CHECKPOINT_FORMAT"]

CHECKPOINT_FORMAT = 1
_META_KEY = "__meta__"
_NAME = re.compile(r"^checkpoint_(\d+)\.npz$")


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"checkpoint meta value of type {type(value).__name__} is not JSON-serialisable")


def save_checkpoint(path: str | os.PathLike, state: Mapping, meta: Mapping) -> Path:
    """Write ``state`` (name -> array or scalar) and ``meta`` to ``path``."""
    if _META_KEY in state:
        raise ValueError(f"{_META_KEY!r} is reserved for checkpoint metadata")
    meta_json = json.dumps({"checkpoint_format": CHECKPOINT_FORMAT, **meta}, default=_json_default)
    members = {name: np.asarray(value) for name, value in state.items()}
    for name, array in members.items():
        if array.dtype == object:
            raise TypeError(f"checkpoint state {name!r} is not a numeric or string array")
    members[_META_KEY] = np.array(meta_json)
    with atomic_open(path, "wb") as handle:
        np.savez_compressed(handle, **members)
    return Path(path)


def load_checkpoint(path: str | os.PathLike) -> tuple[dict, dict]:
    """Return ``(state, meta)``; 0-d arrays come back as Python scalars."""
    with np.load(path, allow_pickle=False) as archive:
        meta = json.loads(str(archive[_META_KEY]))
        state = {name: archive[name] for name in archive.files if name != _META_KEY}
    if meta.get("checkpoint_format", 0) > CHECKPOINT_FORMAT:
        raise ValueError(f"{Path(path).name} was written by a newer checkpoint format ({meta['checkpoint_format']})")
    state = {name: value.item() if value.ndim == 0 else value for name, value in state.items()}
    return state, meta


def checkpoint_path(directory: str | os.PathLike, step: int) -> Path:
    return Path(directory) / f"checkpoint_{step:010d}.npz"


def list_checkpoints(directory: str | os.PathLike) -> list[tuple[int, Path]]:
    """``(step, path)`` of every checkpoint in ``directory``, oldest first."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = [(int(m.group(1)), directory / m.group(0))
             for m in map(_NAME.match, os.listdir(directory)) if m]
    return sorted(found)


def latest_checkpoint(directory: str | os.PathLike) -> Path | None:
    """The checkpoint with the highest step, or None."""
    found = list_checkpoints(directory)
    return found[-1][1] if found else None


def prune_checkpoints(directory: str | os.PathLike, keep: int) -> list[Path]:
    """Delete all but the ``keep`` newest checkpoints; return what was removed."""
    if keep < 1:
        raise ValueError("keep must be at least 1")
    removed = [path for _, path in list_checkpoints(directory)[:-keep]]
    for path in removed:
        path.unlink(missing_ok=True)
    return removed


def write_checkpoint(directory: str | os.PathLike, step: int, state: Mapping, meta: Mapping,
                     keep: int | None = 3) -> Path:
    """Save ``checkpoint_{step:010d}.npz`` in ``directory`` and keep the newest ``keep``."""
    path = save_checkpoint(checkpoint_path(directory, step), state, {"step": step, **meta})
    if keep is not None:
        prune_checkpoints(directory, keep)
    return path
