"""Time-history CSV files (one row every ``history_every`` steps).

Rows are flushed as they are written so a crashed run keeps its history.
A resumed run reopens the file with ``resume_step``: rows recorded after the
checkpoint it restarts from are dropped, so no step appears twice.
"""

from __future__ import annotations

import csv
import io
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .atomic import atomic_write_text

__all__ = ["HistoryWriter", "read_history"]

_INTEGER = re.compile(r"^[-+]?\d+$")


def _format_cell(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))  # shortest text that reads back exactly
    raise TypeError(f"history values must be numbers, got {type(value).__name__}")


def _csv_line(cells: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(cells)
    return buffer.getvalue()


def _complete_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and the rows that have every field (a crash may cut the last)."""
    with open(path, newline="", encoding="utf-8") as handle:
        text = handle.read()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()  # interrupted mid-row
    reader = csv.reader(lines)
    header = next(reader, [])
    return header, [row for row in reader if len(row) == len(header)]


class HistoryWriter:
    """Append-only CSV writer with a fixed column list.

    ``HistoryWriter(path, columns)`` starts a new file (replacing any old one).
    ``HistoryWriter(path, columns, resume_step=s)`` continues an existing file,
    keeping only rows whose ``step_column`` value is <= ``s``.
    """

    def __init__(self, path: str | os.PathLike, columns: Sequence[str],
                 resume_step: int | None = None, step_column: str = "step"):
        self.path = Path(path)
        self.columns = list(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError(f"duplicate history columns: {self.columns}")
        if resume_step is not None and step_column not in self.columns:
            raise ValueError(f"resuming needs a {step_column!r} column")
        self.step_column = step_column
        if resume_step is not None and self.path.exists():
            kept = self._rows_up_to(resume_step)
        else:
            kept = []
        atomic_write_text(self.path, "".join(_csv_line(row) for row in [self.columns, *kept]))
        self.rows_written = len(kept)
        self._file = open(self.path, "a", newline="", encoding="utf-8")

    def _rows_up_to(self, last_step: int) -> list[list[str]]:
        header, rows = _complete_rows(self.path)
        if header != self.columns:
            raise ValueError(f"{self.path.name}: existing columns {header} differ from {self.columns}")
        step = header.index(self.step_column)
        return [row for row in rows if float(row[step]) <= last_step]

    def append(self, row: Mapping | Sequence) -> None:
        """Write one row, given as a mapping by column name or in column order."""
        if isinstance(row, Mapping):
            missing = [c for c in self.columns if c not in row]
            extra = [k for k in row if k not in self.columns]
            if missing or extra:
                raise ValueError(f"history row does not match columns: missing {missing}, unknown {extra}")
            values = [row[c] for c in self.columns]
        else:
            values = list(row)
            if len(values) != len(self.columns):
                raise ValueError(f"history row has {len(values)} values for {len(self.columns)} columns")
        self._file.write(_csv_line([_format_cell(v) for v in values]))
        self._file.flush()
        self.rows_written += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> "HistoryWriter":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def _column_array(cells: list[str]) -> np.ndarray:
    if cells and all(_INTEGER.match(c) for c in cells):
        return np.array([int(c) for c in cells], dtype=np.int64)
    return np.array([float(c) for c in cells], dtype=np.float64)


def read_history(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of a history CSV as arrays (int64 where every value is an integer)."""
    header, rows = _complete_rows(Path(path))
    columns = list(zip(*rows)) if rows else [()] * len(header)
    return {name: _column_array(list(cells)) for name, cells in zip(header, columns)}
