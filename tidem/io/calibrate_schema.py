"""The calibrate case format (``tidem calibrate CASE.yaml``).

A calibrate case names the measured curves, the lab test that reproduces them
(a complete lab case under ``lab:``, :data:`tidem.io.lab_schema.LAB_CASE_SCHEMA`),
the micro-parameters to calibrate with their starting values and bounds, the
method and where the design points run::

    name: my_calibration
    data: {file: curves.csv, units: {stress: kPa, strain: percent}, targets: [q, eps_v]}
    lab: {name: lab, dim: 2, materials: [...], specimen: {...}, test: {type: biaxial, ...}}
    parameters:
      kn: {initial: 3.5e7, lower: 1.0e7, upper: 2.0e8}
      ks_kn: {initial: 0.65, lower: 0.1, upper: 1.0}
      mu: {initial: 0.35, lower: 0.05, upper: 1.5}
    method: {type: improved}
    executor: {type: local}

``data.file`` is relative to the case file.  ``smoke:`` holds dotted overrides
(``lab.specimen.size``, ``method.iterations``) applied by ``--smoke``.
"""

from __future__ import annotations

import copy
from pathlib import Path

from .case_schema import resolve_case_path
from .schema import (POSITIVE, Any, CaseError, ListOf, Open, Param, Section, apply_overrides, deep_merge,
                     load_yaml, show, validate)

__all__ = ["CALIBRATE_CASE_SCHEMA", "load_calibrate_case", "is_calibrate_case", "PARAMETER_NAMES"]

# the names tidem.calibrate.simulator understands besides key paths of the lab case
PARAMETER_NAMES = ("kn", "ks", "ks_kn", "friction", "mu", "rolling_friction", "rolling_stiffness",
                   "modulus")

UNITS = Section({
    "stress": Param(str, None, choices=("Pa", "kPa", "MPa"), doc="unit of sigma3 and q (or a '# units:' line)"),
    "strain": Param(str, None, choices=("1", "fraction", "percent", "%"),
                    doc="unit of eps1 and eps_v (or a '# units:' line)"),
}, doc="units of the data file")

DATA = Section({
    "file": Param(str, doc="measured curves (CSV, tidem.calibrate.data layout), relative to the case file"),
    "units": UNITS,
    "pressures": ListOf(Param(float, bounds=POSITIVE), default=[], doc="confining pressures [Pa] to use; empty = all"),
    "max_strain": Param(float, None, bounds=(Open(0), Open(1)),
                        doc="use the curves up to this axial strain only; unset = all"),
    "load_steps": Param(int, 10, bounds=(2, None), doc="load steps per curve (seed 000 uses 10)"),
    "targets": ListOf(Param(str, choices=("q", "eps_v")), default=["q"], min_items=1,
                      doc="curves fitted: q (seed 000) and optionally eps_v"),
}, doc="the measured curves")

PARAMETER = Section({
    "initial": Param(float, doc="starting value (the normalisation x~ of seed 000 eq. 5)"),
    "lower": Param(float, None, bounds=POSITIVE, doc="lower bound (improved method)"),
    "upper": Param(float, None, bounds=POSITIVE, doc="upper bound (improved method)"),
}, doc="one calibrated parameter")

METHOD = Section({
    "type": Param(str, "improved", choices=("seed000", "improved"), doc="seed 000's one-pass response "
                  "surface (repeated) or the bounded, cross-term design with refinement on the simulator"),
    "design": Param(str, None, choices=("one_factor", "central_composite", "box_behnken"),
                    doc="default one_factor (seed000), central_composite (improved)"),
    "delta": Param(float, 0.1, bounds=(0.001, 0.5), doc="design half-width in normalised parameters"),
    "cross_terms": Param(bool, None, doc="x_i x_j terms in the surface; default false (seed000), true (improved)"),
    "iterations": Param(int, 8, bounds=(1, None), doc="surface passes at most"),
    "tol": Param(float, None, bounds=POSITIVE, doc="stop when a pass moves less than this (normalised)"),
    "trust": Param(float, None, bounds=POSITIVE, doc="largest move of a pass, in units of delta"),
    "refine_iterations": Param(int, 3, bounds=(0, None), doc="Levenberg-Marquardt steps on the simulator (improved)"),
    "fd_step": Param(float, 0.02, bounds=(1e-4, 0.2), doc="finite-difference step of the refinement (normalised)"),
    "min_delta": Param(float, 0.025, bounds=(1e-4, 0.5), doc="smallest design half-width (improved)"),
    "jacobian_radius": Param(float, 1.5, bounds=(0.0, None), doc="refinement: fit residuals and Jacobian to "
                             "every point within this many fd_step of the point (0: forward differences)"),
    "pressure_dependence": Param(str, "independent", choices=("independent", "per_pressure"),
                                 doc="one set for every pressure, or one per pressure with the power laws "
                                     "of seed 000 eq. 14-16 fitted to them"),
}, doc="how the parameters are found")

EXECUTOR = Section({
    "type": Param(str, "local", choices=("local", "dask", "ray", "serial"), doc="where design points run"),
    "workers": Param(int, None, bounds=(1, None), doc="worker processes; default the CPU count"),
    "address": Param(str, None, doc="cluster address (dask, ray); default DASK_SCHEDULER_ADDRESS / RAY_ADDRESS"),
}, doc="where the simulations run")


def _lab_case(value, path, ctx):
    from .case_schema import load_case

    try:
        return load_case(value)
    except CaseError as exc:
        raise CaseError(f"lab.{exc.path}" if exc.path else "lab", exc.message) from None


class _LabCase(Any):
    def validate(self, value, path, ctx):
        if not isinstance(value, dict) or "test" not in value:
            raise CaseError(path, f"expected a lab case mapping with a test: section, got {show(value)}")
        return _lab_case(value, path, ctx)

    def type_name(self) -> str:
        return "lab case"


def _known_parameters(values: dict, path: str, ctx) -> None:
    for name, spec in values["parameters"].items():
        if name not in PARAMETER_NAMES and "." not in name and "[" not in name:
            raise CaseError(f"parameters.{name}", f"unknown parameter; allowed: {', '.join(PARAMETER_NAMES)} "
                                                  "or a key path of the lab case")
        lo, hi = spec["lower"], spec["upper"]
        if lo is not None and hi is not None and not lo < hi:
            raise CaseError(f"parameters.{name}", f"lower {lo:g} must be below upper {hi:g}")
        if (lo is not None and spec["initial"] < lo) or (hi is not None and spec["initial"] > hi):
            raise CaseError(f"parameters.{name}.initial", f"{spec['initial']:g} is outside [lower, upper]")
    if not values["parameters"]:
        raise CaseError("parameters", "name at least one parameter to calibrate")


def _replicates_need_lab(values: dict, path: str, ctx) -> None:
    if values["replicates"] > 1 and values["simulator"] != "lab":
        raise CaseError("replicates", f"{values['replicates']} replicates need simulator: lab "
                                      f"(the {values['simulator']} stand-in has no packing)")


class _Parameters(Any):
    def validate(self, value, path, ctx):
        if not isinstance(value, dict):
            raise CaseError(path, f"expected a mapping of parameter: {{initial, lower, upper}}, got {show(value)}")
        return {str(k): PARAMETER.validate(v, f"{path}.{k}", ctx) for k, v in value.items()}


CALIBRATE_CASE_SCHEMA = Section({
    "name": Param(str, doc="case name"),
    "data": DATA,
    "lab": _LabCase(doc="the lab case that reproduces the measured test (a compression test)"),
    "parameters": _Parameters(doc="calibrated parameters: name -> {initial, lower, upper}"),
    "method": METHOD,
    "executor": EXECUTOR,
    "simulator": Param(str, "lab", choices=("lab", "closed_form"),
                       doc="lab: the DEM lab test; closed_form: a closed-form stand-in "
                           "(tidem.calibrate.synthetic) that checks the case and its outputs in seconds"),
    "replicates": Param(int, 1, bounds=(1, None),
                        doc="packings per parameter set (the lab case's seed and the next ones): the "
                            "simulated curves are their mean, which scatters less in the parameters; "
                            "the measured curves of a synthetic check must be made the same way"),
    "preparation": Param(str, "each_point", choices=("each_point", "fixed"),
                         doc="each_point: every point consolidates the densified sample with its own "
                             "materials; fixed: the sample is consolidated once with the lab case's "
                             "materials and every point re-equilibrates that specimen with its own "
                             "(tidem.calibrate.simulator), which removes the chaos of consolidation"),
    "smoke": Any(default={}, doc="overrides (dotted keys) applied by --smoke for a reduced run"),
}, rules=[_known_parameters, _replicates_need_lab])


def is_calibrate_case(data) -> bool:
    return isinstance(data, dict) and "lab" in data and "parameters" in data


def load_calibrate_case(path_or_dict, overrides=(), smoke: bool = False) -> dict:
    """Read, override (``smoke:`` then ``key.path=value``) and validate a calibrate
    case; ``data.file`` is made absolute against the case file's folder."""
    if isinstance(path_or_dict, dict):
        source, base, data = None, None, copy.deepcopy(path_or_dict)
    else:
        path = Path(path_or_dict)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise CaseError("", f"cannot read {path}: {exc.strerror or exc}") from None
        source, base, data = str(path), path.parent, load_yaml(text, str(path))
    try:
        if not isinstance(data, dict):
            raise CaseError("", f"expected a mapping at the top level, got {show(data)}")
        if smoke:
            smoke_part = data.get("smoke") or {}
            data = deep_merge({k: v for k, v in data.items() if k != "smoke"}, smoke_part, origin="smoke")
            data["smoke"] = smoke_part
        data = apply_overrides(data, overrides)
        case = validate(CALIBRATE_CASE_SCHEMA, data)
    except CaseError as exc:
        raise exc.with_source(source) from None
    case["data"]["file"] = resolve_case_path(case["data"]["file"], base)
    return case
