"""Results of design points on disk, keyed by a hash of the simulation and its parameters.

A calibration that is interrupted and started again finds every finished point
here and simulates only the others.  One JSON file per point
(``<hash>.json``: the parameters and the result), written atomically as the
point finishes, so a crash leaves only complete files.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

__all__ = ["PointCache", "point_key"]


def _canonical(values: dict) -> dict:
    # repr of a float is exact: two parameter sets share a key only when equal
    return {str(k): repr(float(v)) for k, v in sorted(values.items())}


def point_key(simulation: str, values: dict) -> str:
    """Hash of a simulation's identity (its case) and one parameter set."""
    text = json.dumps({"simulation": simulation, "parameters": _canonical(values)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class PointCache:
    """``folder``: where the results live (created on first write).  ``None``: no
    cache (every lookup misses, nothing is written)."""

    def __init__(self, folder=None):
        self.folder = None if folder is None else Path(folder)
        self.hits = 0
        self.writes = 0

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def get(self, simulation: str, values: dict):
        if self.folder is None:
            return None
        path = self._path(point_key(simulation, values))
        if not path.is_file():
            return None
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None        # an unreadable entry is computed again
        self.hits += 1
        return entry["result"]

    def put(self, simulation: str, values: dict, result) -> None:
        if self.folder is None:
            return
        from ..io import atomic_write_text

        self.folder.mkdir(parents=True, exist_ok=True)
        entry = {"parameters": {k: float(v) for k, v in values.items()}, "result": result}
        atomic_write_text(self._path(point_key(simulation, values)), json.dumps(entry) + "\n")
        self.writes += 1

    def __len__(self) -> int:
        return 0 if self.folder is None or not self.folder.is_dir() else len(list(self.folder.glob("*.json")))
