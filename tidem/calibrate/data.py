"""Measured lab curves in: the CSV layout, its units, and its checks.

Layout (one file, one row per sample, any number of tests)::

    # units: stress=kPa strain=percent
    sigma3,eps1,q,eps_v
    100,0.0,0.0,0.0
    100,0.5,95.2,0.11
    ...
    200,0.0,0.0,0.0

Columns (order free, names case-sensitive):

* ``sigma3`` confining pressure of the test (required; one curve per value);
* ``eps1`` axial strain, shortening positive (required);
* ``q`` deviatoric stress sigma1 - sigma3 (required);
* ``eps_v`` volumetric strain, contraction positive (optional; 2D: areal);
* ``cycle`` cycle number of a cyclic test (optional; lets eps1 reverse).

Units: ``stress`` in Pa, kPa or MPa (sigma3 and q), ``strain`` as a fraction
(``1``) or in ``percent``; given in a ``# units:`` header line or by the case
file (``data.units``); where both are given they must agree.  Every problem is
a one-line ``DataError`` naming the file, the column and the row.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["DataError", "Curve", "read_curves", "write_curves", "STRESS_UNITS", "STRAIN_UNITS",
           "REQUIRED_COLUMNS", "OPTIONAL_COLUMNS", "parse_units"]

STRESS_UNITS = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6}
STRAIN_UNITS = {"1": 1.0, "fraction": 1.0, "percent": 1e-2, "%": 1e-2}
REQUIRED_COLUMNS = ("sigma3", "eps1", "q")
OPTIONAL_COLUMNS = ("eps_v", "cycle")


class DataError(ValueError):
    """A problem in a measured-data file (one line)."""


@dataclass
class Curve:
    """One measured test in SI units: confining pressure ``sigma3`` [Pa], axial
    strain ``eps1``, deviator ``q`` [Pa], optional ``eps_v`` and ``cycle``."""

    sigma3: float
    eps1: np.ndarray
    q: np.ndarray
    eps_v: np.ndarray | None = None
    cycle: np.ndarray | None = None
    source: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def q_peak(self) -> float:
        return float(np.max(self.q))

    def label(self) -> str:
        return f"sigma3 = {self.sigma3 / 1e3:g} kPa"


def parse_units(text: str, where: str) -> dict:
    """``stress=kPa strain=percent`` (spaces or commas) -> {"stress": ..., "strain": ...}."""
    units = {}
    for part in text.replace(",", " ").split():
        if "=" not in part:
            raise DataError(f"{where}: units {part!r} must be written key=value (stress=kPa strain=1)")
        key, value = (s.strip() for s in part.split("=", 1))
        allowed = {"stress": STRESS_UNITS, "strain": STRAIN_UNITS}.get(key)
        if allowed is None:
            raise DataError(f"{where}: unknown unit key {key!r}; allowed: stress, strain")
        if value not in allowed:
            raise DataError(f"{where}: unknown {key} unit {value!r}; allowed: {', '.join(allowed)}")
        units[key] = value
    return units


def _header_units(lines: list[str], where: str) -> dict:
    for line in lines:
        body = line.lstrip("#").strip()
        if body.lower().startswith("units:"):
            return parse_units(body.split(":", 1)[1], where)
    return {}


def _resolve_units(file_units: dict, case_units: dict | None, where: str) -> dict:
    case_units = dict(case_units or {})
    for key in ("stress", "strain"):
        a, b = file_units.get(key), case_units.get(key)
        if a is not None and b is not None and STRESS_UNITS.get(a, STRAIN_UNITS.get(a)) != \
                STRESS_UNITS.get(b, STRAIN_UNITS.get(b)):
            raise DataError(f"{where}: the file says {key}={a}, the case file {key}={b}")
        if a is None and b is None:
            raise DataError(f"{where}: {key} unit not stated; add a '# units: stress=kPa strain=percent' "
                            "line or data.units in the case file")
    return {**case_units, **file_units}


def _numbers(rows: list[dict], column: str, where: str, optional: bool = False) -> np.ndarray:
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        text = (row.get(column) or "").strip()
        if text == "" and optional:
            out[i] = np.nan
            continue
        try:
            out[i] = float(text)
        except ValueError:
            raise DataError(f"{where}: column {column!r}, data row {i + 1}: {text!r} is not a number") from None
        if not np.isfinite(out[i]):
            raise DataError(f"{where}: column {column!r}, data row {i + 1}: not a finite number")
    return out


def _check_plausible(where: str, sigma3: np.ndarray, q: np.ndarray, eps1: np.ndarray, units: dict):
    """Catch a wrong unit: pressures outside 100 Pa - 1 GPa, strains above 100 %."""
    lo, hi = float(sigma3.min()), float(sigma3.max())
    if lo <= 0.0:
        raise DataError(f"{where}: column 'sigma3' must be positive (compression), got {lo:g} Pa")
    if lo < 1e2 or hi > 1e9:
        raise DataError(f"{where}: confining pressures {lo:g} .. {hi:g} Pa are implausible; "
                        f"check the stress unit ({units['stress']})")
    if float(np.max(np.abs(q))) > 100.0 * hi:
        raise DataError(f"{where}: q reaches {np.max(np.abs(q)) / hi:.3g} x sigma3; check the stress unit")
    if float(np.max(np.abs(eps1))) >= 1.0:
        raise DataError(f"{where}: axial strains reach {np.max(np.abs(eps1)):g} (100 % or more); "
                        f"check the strain unit ({units['strain']})")


def _split_curves(where: str, table: dict, source: str) -> list[Curve]:
    curves = []
    order = list(dict.fromkeys(table["sigma3"].tolist()))   # first-seen order
    for s3 in order:
        on = table["sigma3"] == s3
        eps1 = table["eps1"][on]
        cycle = table["cycle"][on] if "cycle" in table else None
        if cycle is not None and np.all(np.isnan(cycle)):
            cycle = None
        if eps1.size < 3:
            raise DataError(f"{where}: the test at sigma3 = {s3:g} Pa has {eps1.size} rows; needs 3 or more")
        if cycle is None:
            bad = np.nonzero(np.diff(eps1) <= 0.0)[0]
            if bad.size:
                k = int(bad[0])
                raise DataError(f"{where}: eps1 of the test at sigma3 = {s3:g} Pa does not increase "
                                f"after its sample {k + 1} ({eps1[k]:g} -> {eps1[k + 1]:g}); "
                                "add a 'cycle' column for cyclic tests")
        eps_v = table["eps_v"][on] if "eps_v" in table else None
        if eps_v is not None and np.any(np.isnan(eps_v)):
            eps_v = None
        curves.append(Curve(float(s3), eps1, table["q"][on], eps_v, cycle, source))
    return curves


def read_curves(path, units: dict | None = None, text: str | None = None) -> list[Curve]:
    """The curves of a measured-data CSV, in SI units, one per confining pressure
    (in the order they first appear).  ``units``: the case file's ``data.units``."""
    where = f"data file {path}"
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise DataError(f"{where}: cannot read it ({exc.strerror or exc})") from None
    lines = text.splitlines()
    comments = [line for line in lines if line.lstrip().startswith("#")]
    body = [line for line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not body:
        raise DataError(f"{where}: no header row and no data")
    u = _resolve_units(_header_units(comments, where), units, where)
    reader = csv.DictReader(io.StringIO("\n".join(body)))
    columns = [c.strip() for c in (reader.fieldnames or [])]
    reader.fieldnames = columns
    for name in REQUIRED_COLUMNS:
        if name not in columns:
            raise DataError(f"{where}: missing column {name!r} (columns: {', '.join(columns)}; "
                            f"required: {', '.join(REQUIRED_COLUMNS)})")
    unknown = [c for c in columns if c not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    if unknown:
        raise DataError(f"{where}: unknown column {unknown[0]!r}; allowed: "
                        f"{', '.join(REQUIRED_COLUMNS + OPTIONAL_COLUMNS)}")
    rows = list(reader)
    table = {c: _numbers(rows, c, where, optional=c in OPTIONAL_COLUMNS) for c in columns}
    stress, strain = STRESS_UNITS[u["stress"]], STRAIN_UNITS[u["strain"]]
    table["sigma3"] = table["sigma3"] * stress
    table["q"] = table["q"] * stress
    table["eps1"] = table["eps1"] * strain
    if "eps_v" in table:
        table["eps_v"] = table["eps_v"] * strain
    _check_plausible(where, table["sigma3"], table["q"], table["eps1"], u)
    return _split_curves(where, table, str(path))


def write_curves(path, curves: list[Curve], stress: str = "kPa", strain: str = "percent",
                 comment: str = "") -> None:
    """Write curves in the layout :func:`read_curves` reads (units in the header)."""
    from ..io import atomic_write_text

    s, e = STRESS_UNITS[stress], STRAIN_UNITS[strain]
    with_ev = all(c.eps_v is not None for c in curves)
    lines = [f"# {line}" for line in comment.splitlines() if line.strip()]
    lines.append(f"# units: stress={stress} strain={strain}")
    lines.append("sigma3,eps1,q" + (",eps_v" if with_ev else ""))
    for c in curves:
        for k in range(len(c.eps1)):
            row = [c.sigma3 / s, c.eps1[k] / e, c.q[k] / s] + ([c.eps_v[k] / e] if with_ev else [])
            lines.append(",".join(f"{v:.10g}" for v in row))
    atomic_write_text(path, "\n".join(lines) + "\n")
