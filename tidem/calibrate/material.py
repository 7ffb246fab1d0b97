"""The calibrated material file: written by ``tidem calibrate``, read by later cases.

``material.yaml`` holds, under ``material:``, an entry of a case's
``materials:`` list (name, density, kn, ks, friction, ...: the engine's keys,
:data:`tidem.io.case_schema.MATERIAL`), and beside it what it came from: each
calibrated parameter with its standard error and bounds, the objective and the
per-curve RMS, the measured data (file, SHA-256, pressures), the lab case's
conditions, the method and the tidem version.  With ``per_pressure``
calibration ``pressure_laws`` gives k = coefficient (sigma3 / pa)^exponent for
each parameter (seed 000 eq. 14-16) and ``material:`` the values at the middle
pressure; :func:`material_at` evaluates the laws at another stress.

A case names the file in its materials list::

    materials:
      - material_file: ../calibration/material.yaml   # relative to the case file
        name: rockfill                                # optional: keys given here win

:func:`resolve_material_files` replaces such entries before validation and
returns the files it used, for the run to record.
"""

from __future__ import annotations

import copy
import hashlib
from pathlib import Path

import numpy as np
import yaml

from .. import __version__

__all__ = ["write_material", "load_material", "material_at", "resolve_material_files", "MaterialFileError"]

FILE_KEY = "material_file"


class MaterialFileError(ValueError):
    """A material file that cannot be used (one line)."""


def _sha256(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _material_entry(lab: dict, values: dict) -> dict:
    """The particles' material of ``lab`` with the calibrated ``values`` written in."""
    from .simulator import apply_parameters

    case = apply_parameters(lab, values)
    name = case["specimen"]["material"]
    m = dict(next(m for m in case["materials"] if m["name"] == name))
    m.pop("restitution", None)
    return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in m.items() if v is not None}


def write_material(path, case: dict, lab: dict, curves, results, pressure_laws=None) -> Path:
    """Write ``material.yaml`` for a finished calibration (:mod:`.calibration`)."""
    from ..io import atomic_write_text

    middle = results[len(results) // 2][1]
    values = dict(zip(middle.names, map(float, middle.values)))
    entry = _material_entry(lab, values)
    calibrations = []
    for steps, cal in results:
        calibrations.append({
            "pressures": [float(p) for p in steps.pressures],
            "parameters": {n: {"value": float(v), "std": float(s)}
                           for n, v, s in zip(cal.names, cal.values, cal.std)},
            "objective": float(cal.objective),
            "rms": [{k: float(v) for k, v in row.items()} for row in cal.per_curve],
            "simulations": int(cal.simulations)})
    doc = {
        "tidem_version": __version__,
        "material": entry,
        "parameters": {n: {"value": float(v), "std": float(s),
                           "initial": float(case["parameters"][n]["initial"]),
                           "lower": case["parameters"][n]["lower"], "upper": case["parameters"][n]["upper"]}
                       for n, v, s in zip(middle.names, middle.values, middle.std)},
        "calibrations": calibrations,
        "pressure_laws": pressure_laws,
        "data": {"file": str(case["data"]["file"]), "sha256": _sha256(case["data"]["file"]),
                 "pressures": [float(c.sigma3) for c in curves],
                 "max_strain": float(max(np.max(c.eps1) for c in curves)),
                 "load_steps": int(case["data"]["load_steps"]), "targets": list(case["data"]["targets"])},
        "conditions": {"case": case["name"], "test": lab["test"]["type"], "dim": lab["dim"],
                       "specimen": {k: lab["specimen"][k] for k in ("shape", "size", "porosity", "psd")},
                       "seed": lab["seed"], "replicates": int(case["replicates"]),
                       "preparation": case["preparation"],
                       "strain_rate": lab["test"]["strain_rate"],
                       "inertial_number": lab["test"].get("inertial_number")},
        "method": {k: v for k, v in case["method"].items()},
    }
    text = "# calibrated by tidem calibrate: 'material' is an entry of a case's materials list\n"
    text += yaml.safe_dump(_plain(doc), sort_keys=False, default_flow_style=None)
    atomic_write_text(path, text)
    return Path(path)


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def load_material(path) -> dict:
    """Read a material file; returns its mapping, ``material`` checked against the
    case format's material declaration (a bad file is a MaterialFileError)."""
    from ..io.case_schema import MATERIAL
    from ..io.schema import CaseError, load_yaml, validate

    try:
        doc = load_yaml(Path(path).read_text(encoding="utf-8"), str(path))
    except OSError as exc:
        raise MaterialFileError(f"material file {path}: cannot read it ({exc.strerror or exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("material"), dict):
        raise MaterialFileError(f"material file {path}: no 'material:' mapping")
    try:
        doc["material"] = validate(MATERIAL, doc["material"])
    except CaseError as exc:
        raise MaterialFileError(f"material file {path}: {exc.message} at material.{exc.path}") from None
    doc["path"] = str(path)
    return doc


def material_at(doc: dict, sigma3: float) -> dict:
    """The material of a loaded file at confining stress ``sigma3`` [Pa]: the
    pressure laws (seed 000 eq. 14-16) where the file has them, else as it is."""
    m = copy.deepcopy(doc["material"])
    laws = doc.get("pressure_laws") or {}
    if not laws:
        return m
    from .simulator import ALIASES, RATIO

    value = {n: law["coefficient"] * (sigma3 / law["pa"]) ** law["exponent"] for n, law in laws.items()}
    for name, v in value.items():
        key = ALIASES.get(name, name)
        if key != RATIO:
            m[key] = float(v)
    if RATIO in value:
        m["ks"] = float(value[RATIO]) * m["kn"]
    return m


def resolve_material_files(data: dict, base_dir=None) -> tuple[dict, list[str]]:
    """A copy of a raw case mapping whose ``materials`` entries with a
    ``material_file:`` key are replaced by the file's material (other keys of the
    entry override it); returns it and the files used (absolute paths)."""
    out = copy.deepcopy(data)
    used = []
    for i, entry in enumerate(out.get("materials") or []):
        if not isinstance(entry, dict) or FILE_KEY not in entry:
            continue
        path = Path(entry[FILE_KEY])
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        try:
            material = load_material(path)["material"]
        except MaterialFileError as exc:
            raise MaterialFileError(f"materials[{i}].{FILE_KEY}: {exc}") from None
        material.update({k: v for k, v in entry.items() if k != FILE_KEY})
        if "kn" in entry and "ks" not in entry:
            material["ks"] = None            # the case's kn: ks follows it, as in any case
        out["materials"][i] = {k: v for k, v in material.items() if v is not None}
        used.append(str(path.resolve()))
    return out, used
