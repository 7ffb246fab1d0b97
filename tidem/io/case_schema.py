"""The tidem case-file format, declared once for validation and docs.

``load_case`` reads a YAML case, applies the ``smoke:`` overrides (when
asked) and then ``--set`` overrides, validates, and returns the resolved
dict that the engine consumes. Resolution also normalises a few things so
the engine need not: ``ks`` defaults to ``kn``, ``damping_ratio`` is always
set (derived from ``restitution`` when that is given), wall normals and axes
are unit vectors, ``open: [top]`` names the real face, missing ``material``
references point at the first material, and a ``file`` generator's path is
relative to the case file.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Iterable

from .schema import (
    NON_NEGATIVE, POSITIVE, Any, CaseError, Context, ListOf, Open, Param, Section,
    Union, Vector, apply_overrides, deep_merge, exactly_one_of,
    less_than, load_yaml, show, validate,
)

__all__ = ["CASE_SCHEMA", "load_case", "damping_ratio_from_restitution", "BOX_FACES"]


def _child(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# --------------------------------------------------------------------------
# Derived values and rules
# --------------------------------------------------------------------------

def damping_ratio_from_restitution(restitution: float) -> float:
    """Critical-damping ratio of a linear spring-dashpot giving this restitution."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(math.pi ** 2 + log_e ** 2)


def _resolve_stiffness(values: dict, path: str, ctx: Context) -> None:
    mode = values["stiffness"]
    if mode == "modulus":
        if values["modulus"] is None:
            raise CaseError(_child(path, "modulus"), "required when stiffness is 'modulus'")
        for key in ("kn", "ks"):
            if values[key] is not None:
                raise CaseError(_child(path, key), "not used when stiffness is 'modulus'; give modulus only")
        return
    if values["kn"] is None:
        raise CaseError(_child(path, "kn"), f"required when stiffness is {mode!r}")
    if values["modulus"] is not None:
        raise CaseError(_child(path, "modulus"), "only used when stiffness is 'modulus'")
    if values["ks"] is None:
        values["ks"] = values["kn"]


def _restitution_or_damping(values: dict, path: str, ctx: Context) -> None:
    # both may be present when they agree: a resolved case (both filled) must load again
    restitution, ratio = values["restitution"], values["damping_ratio"]
    if restitution is None or ratio is None:
        return
    if not math.isclose(ratio, damping_ratio_from_restitution(restitution), rel_tol=1e-9, abs_tol=1e-12):
        raise CaseError(_child(path, "damping_ratio"),
                        "conflicts with restitution; give only one of restitution, damping_ratio")


def _resolve_damping(values: dict, path: str, ctx: Context) -> None:
    if values["restitution"] is not None:
        values["damping_ratio"] = damping_ratio_from_restitution(values["restitution"])
    elif values["damping_ratio"] is None:
        values["damping_ratio"] = 0.0


def _rolling_needs_its_law(values: dict, path: str, ctx: Context) -> None:
    if values["contact"] == "rolling":
        return
    for key, unset in (("rolling_friction", 0.0), ("rolling_stiffness", None)):
        if values[key] != unset:
            raise CaseError(_child(path, key), "only used with contact: rolling")


def _norm(vector: list[float]) -> float:
    return math.sqrt(sum(c * c for c in vector))


def _unit_vector(key: str):
    def rule(values: dict, path: str, ctx: Context) -> None:
        length = _norm(values[key])
        if length == 0.0:
            raise CaseError(_child(path, key), f"{show(values[key])} has zero length")
        values[key] = [c / length for c in values[key]]
    return rule


def _distinct_points(*keys: str):
    def rule(values: dict, path: str, ctx: Context) -> None:
        for first, second in zip(keys, keys[1:]):
            if values[first] == values[second]:
                raise CaseError(_child(path, second), f"coincides with {first}; the wall would be degenerate")
    return rule


def _rect_corners_square(values: dict, path: str, ctx: Context) -> None:
    ab = [b - a for a, b in zip(values["a"], values["b"])]
    bc = [c - b for b, c in zip(values["b"], values["c"])]
    cosine = sum(x * y for x, y in zip(ab, bc)) / (_norm(ab) * _norm(bc))
    if abs(cosine) > 1e-6:
        raise CaseError(_child(path, "c"), "a, b, c must be consecutive corners (b-a perpendicular to c-b)")


BOX_FACES = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax", "top")


def _resolve_open_faces(values: dict, path: str, ctx: Context) -> None:
    top = "zmax" if ctx.dim == 3 else "ymax"
    faces = []
    for i, face in enumerate(values["open"]):
        if ctx.dim == 2 and face in ("zmin", "zmax"):
            raise CaseError(f"{path}.open[{i}]", f"{face!r} does not exist in a 2D case; allowed: xmin, xmax, ymin, ymax, top")
        face = top if face == "top" else face
        if face not in faces:
            faces.append(face)
    values["open"] = faces


def _lattice_without_overlap(values: dict, path: str, ctx: Context) -> None:
    if 2.0 * values["radius"] > values["spacing"]:
        raise CaseError(_child(path, "radius"),
                        f"{show(values['radius'])} makes neighbours overlap; allowed: <= spacing/2 = {values['spacing'] / 2:g}")


def _sieve_curve(values: dict, path: str, ctx: Context) -> None:
    sizes, passing = values["sizes"], values["passing"]
    if len(sizes) != len(passing):
        raise CaseError(_child(path, "passing"), f"has {len(passing)} values but sizes has {len(sizes)}")
    if any(b <= a for a, b in zip(sizes, sizes[1:])):
        raise CaseError(_child(path, "sizes"), "must increase strictly")
    if any(b < a for a, b in zip(passing, passing[1:])):
        raise CaseError(_child(path, "passing"), "must not decrease")
    if not math.isclose(passing[-1], 1.0, abs_tol=1e-9):
        raise CaseError(_child(path, "passing"), f"must end at 1 (100 % passing the largest size), got {passing[-1]:g}")


def _resolve_material_references(values: dict, path: str, ctx: Context) -> None:
    names = [material["name"] for material in values["materials"]]
    users = [(f"walls[{i}]", wall) for i, wall in enumerate(values["walls"])]
    users.append(("particles.generator", values["particles"]["generator"]))
    for where, item in users:
        name = item.get("material")
        if name is None:
            item["material"] = names[0]
        elif name not in names:
            message = f"unknown material {name!r}; defined: {', '.join(names)}"
            close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
            raise CaseError(f"{where}.material", message + (f"; did you mean {close[0]!r}?" if close else ""))


# --------------------------------------------------------------------------
# Declarations
# --------------------------------------------------------------------------

def _zeros(ctx: Context) -> list[float]:
    return [0.0] * ctx.dim


def _gravity(ctx: Context) -> list[float]:
    return [0.0, 0.0, -9.81] if ctx.dim == 3 else [0.0, -9.81]


def _auto_or_positive(unit: str, doc: str) -> Param:
    return Param(float, "auto", bounds=POSITIVE, keywords=("auto",), unit=unit, doc=doc)


def _material_ref() -> Param:
    return Param(str, None, doc="material name; unset = the first material")


def _velocity() -> Vector:
    return Vector("dim", default=_zeros, default_doc="zeros", unit="m/s", doc="translation velocity")


ENGINE = Section({
    "dt": _auto_or_positive("s", "time step; auto = dt_safety x critical time step"),
    "dt_safety": Param(float, 0.2, bounds=(Open(0), 1), doc="fraction of the critical time step used when dt is auto"),
    "skin": _auto_or_positive("m", "neighbour-list skin distance; auto derives it from the radii"),
    "gravity": Vector("dim", default=_gravity, default_doc="[0, 0, -9.81] in 3D, [0, -9.81] in 2D",
                      unit="m/s^2", doc="gravitational acceleration"),
    "local_damping": Param(float, 0.0, bounds=(0, Open(1)), doc="local (non-viscous) damping coefficient, as in PFC"),
    "viscous_damping": Param(float, 0.0, bounds=NON_NEGATIVE, unit="1/s", doc="global mass-proportional viscous damping"),
    "track_energy": Param(bool, True, doc="accumulate kinetic, strain, friction and damping energy"),
    "max_kinetic_energy": _auto_or_positive("J", "runaway guard: stop when total kinetic energy exceeds this"),
}, doc="time integration and damping")

DOMAIN = Section({
    "lo": Vector("dim", unit="m", doc="lower corner"),
    "hi": Vector("dim", unit="m", doc="upper corner"),
}, doc="simulation box; particles leaving it are reported", rules=[less_than("lo", "hi")])

MATERIAL = Section({
    "name": Param(str, doc="name that walls and particles refer to"),
    "density": Param(float, bounds=POSITIVE, unit="kg/m^3", doc="solid density"),
    "kn": Param(float, None, bounds=POSITIVE, unit="N/m", doc="normal stiffness (stiffness: contact or series)"),
    "ks": Param(float, None, bounds=POSITIVE, unit="N/m", doc="shear stiffness; unset = kn"),
    "friction": Param(float, 0.5, bounds=NON_NEGATIVE, doc="Coulomb friction coefficient"),
    "restitution": Param(float, None, bounds=(Open(0), 1), doc="coefficient of restitution (instead of damping_ratio)"),
    "damping_ratio": Param(float, None, bounds=(0, Open(1)), default_doc="0",
                           doc="normal viscous damping ratio; derived from restitution when that is given"),
    "contact": Param(str, "linear", choices=("linear", "rolling"),
                     doc="contact law: linear, or rolling (linear plus a rolling moment, seed 003 eq. 2); "
                         "a World uses the first material's"),
    "stiffness": Param(str, "contact", choices=("contact", "series", "modulus"),
                       doc="contact: kn is the contact stiffness; series: kn per particle, combined in series; "
                           "modulus: derived from modulus and radii"),
    "modulus": Param(float, None, bounds=POSITIVE, unit="Pa", doc="effective modulus (stiffness: modulus)"),
    # rolling resistance (contact: rolling); further keys of the engine's materials go here
    "rolling_friction": Param(float, 0.0, bounds=NON_NEGATIVE,
                              doc="rolling resistance coefficient mu_r: |M| <= mu_r R_eff Fn (contact: rolling)"),
    "rolling_stiffness": Param(float, None, bounds=POSITIVE, unit="N m/rad",
                               doc="rolling stiffness k_r (contact: rolling); unset = ks R_eff^2, as in PFC"),
}, rules=[_resolve_stiffness, _restitution_or_damping, _resolve_damping, _rolling_needs_its_law])

WALL = Union({
    "plane": Section({
        "point": Vector("dim", unit="m", doc="a point on the plane"),
        "normal": Vector("dim", doc="normal pointing into the granular domain (normalised)"),
        "velocity": _velocity(),
        "material": _material_ref(),
    }, doc="infinite plane (a line in 2D)", rules=[_unit_vector("normal")]),
    "box": Section({
        "lo": Vector("dim", unit="m", doc="lower corner"),
        "hi": Vector("dim", unit="m", doc="upper corner"),
        "open": ListOf(Param(str, choices=BOX_FACES), default=["top"],
                       doc="faces left open; top = zmax in 3D, ymax in 2D"),
        "material": _material_ref(),
    }, doc="container made of axis-aligned faces", rules=[less_than("lo", "hi"), _resolve_open_faces]),
    "segment": Section({
        "a": Vector(2, unit="m", doc="first end"),
        "b": Vector(2, unit="m", doc="second end"),
        "velocity": _velocity(),
        "material": _material_ref(),
    }, doc="finite line segment", dims=(2,), rules=[_distinct_points("a", "b")]),
    "rect": Section({
        "a": Vector(3, unit="m", doc="first corner"),
        "b": Vector(3, unit="m", doc="second corner"),
        "c": Vector(3, unit="m", doc="third corner (b-a perpendicular to c-b)"),
        "velocity": _velocity(),
        "material": _material_ref(),
    }, doc="finite rectangle given by three consecutive corners", dims=(3,),
        rules=[_distinct_points("a", "b", "c"), _rect_corners_square]),
    "cylinder": Section({
        "center": Vector(3, unit="m", doc="centre of the base (or of the axis line when height is unset)"),
        "axis": Vector(3, default=[0.0, 0.0, 1.0], doc="axis direction (normalised)"),
        "radius": Param(float, bounds=POSITIVE, unit="m", doc="inner radius"),
        "height": Param(float, None, bounds=POSITIVE, unit="m", doc="length along the axis; unset = infinite"),
        "radial_velocity": Param(float, 0.0, unit="m/s", doc="rate of change of the radius (servo / membrane)"),
        "material": _material_ref(),
    }, doc="cylindrical side wall, particles inside", dims=(3,), rules=[_unit_vector("axis")]),
}, doc="wall kind")

_UPSCALE = Param(float, 1.0, bounds=POSITIVE, doc="up-scaling factor: all diameters are multiplied by it")

PSD = Union({
    "uniform": Section({
        "rmin": Param(float, bounds=POSITIVE, unit="m", doc="smallest radius"),
        "rmax": Param(float, bounds=POSITIVE, unit="m", doc="largest radius"),
        "upscale": _UPSCALE,
    }, doc="radii uniformly distributed", rules=[less_than("rmin", "rmax")]),
    "mono": Section({
        "radius": Param(float, bounds=POSITIVE, unit="m", doc="radius of every particle"),
        "upscale": _UPSCALE,
    }, doc="one size"),
    "sieve": Section({
        "sizes": ListOf(Param(float, bounds=POSITIVE), min_items=2, unit="m", doc="sieve sizes (diameters), increasing"),
        "passing": ListOf(Param(float, bounds=(0, 1)), min_items=2, doc="mass fraction passing each size, ending at 1"),
        "upscale": _UPSCALE,
    }, doc="grading curve from a sieve analysis", rules=[_sieve_curve]),
    "fractal": Section({
        "dmin": Param(float, bounds=POSITIVE, unit="m", doc="smallest diameter"),
        "dmax": Param(float, bounds=POSITIVE, unit="m", doc="largest diameter"),
        "D": Param(float, bounds=(Open(0), Open(3)), doc="fractal dimension of the number distribution"),
        "upscale": _UPSCALE,
    }, doc="fractal (power-law) distribution", rules=[less_than("dmin", "dmax")]),
}, doc="particle size distribution")

_COUNT = Param(int, None, bounds=(1, None), doc="number of particles (instead of porosity)")
_POROSITY = Param(float, None, bounds=(Open(0), Open(1)), doc="target porosity (instead of count)")

GENERATOR = Union({
    "random_box": Section({
        "count": _COUNT,
        "porosity": _POROSITY,
        "lo": Vector("dim", unit="m", doc="lower corner of the fill region"),
        "hi": Vector("dim", unit="m", doc="upper corner of the fill region"),
        "psd": PSD,
        "material": _material_ref(),
    }, doc="random non-overlapping placement in a box",
        rules=[exactly_one_of("count", "porosity"), less_than("lo", "hi")]),
    "random_cylinder": Section({
        "count": _COUNT,
        "porosity": _POROSITY,
        "center": Vector(3, unit="m", doc="centre of the base"),
        "radius": Param(float, bounds=POSITIVE, unit="m", doc="cylinder radius"),
        "height": Param(float, bounds=POSITIVE, unit="m", doc="cylinder height (along z)"),
        "psd": PSD,
        "material": _material_ref(),
    }, doc="random placement in a vertical cylinder", dims=(3,), rules=[exactly_one_of("count", "porosity")]),
    "lattice": Section({
        "lo": Vector("dim", unit="m", doc="lower corner"),
        "hi": Vector("dim", unit="m", doc="upper corner"),
        "spacing": Param(float, bounds=POSITIVE, unit="m", doc="distance between lattice sites"),
        "jitter": Param(float, 0.0, bounds=NON_NEGATIVE, unit="m", doc="maximum random offset of each site"),
        "radius": Param(float, bounds=POSITIVE, unit="m", doc="particle radius"),
        "material": _material_ref(),
    }, doc="regular grid", rules=[less_than("lo", "hi"), _lattice_without_overlap]),
    "file": Section({
        "path": Param(str, doc="text file with x y (z) r per line, optionally .gz; relative to the case file"),
        "material": _material_ref(),
    }, doc="read particles from a file"),
}, doc="how the initial packing is created")

PARTICLES = Section({
    "generator": GENERATOR,
    "deposit": Section({
        "enabled": Param(bool, True, doc="settle the packing under gravity before the run"),
    }, doc="gravity deposition"),
}, doc="initial particles")

RUN = Section({
    "time": Param(float, None, bounds=POSITIVE, unit="s", doc="simulated time (instead of steps)"),
    "steps": Param(int, None, bounds=(1, None), doc="number of time steps (instead of time)"),
    "history_every": Param(int, 100, bounds=(1, None), doc="steps between history rows"),
    "snapshot_every": Param(int, 0, bounds=NON_NEGATIVE, doc="steps between snapshots; 0 = start and end only"),
    "checkpoint_every": Param(int, 0, bounds=NON_NEGATIVE, doc="steps between checkpoints; 0 = end only"),
    "snapshot_field": Param(str, "speed", choices=("speed", "radius", "z", "material", "contacts"),
                            doc="colouring of snapshots (z = vertical coordinate, y in 2D)"),
    "vtk": Param(bool, False, doc="also write a VTK (.vtp/.pvd) time series"),
    "progress": Param(bool, True, doc="show a progress bar on a terminal"),
}, doc="run length and output", rules=[exactly_one_of("time", "steps")])

CASE_SCHEMA = Section({
    "name": Param(str, doc="case name, used for output names"),
    "dim": Param(int, 3, choices=(2, 3), doc="2 = disks, 3 = spheres"),
    "seed": Param(int, 0, bounds=NON_NEGATIVE, doc="random seed; same seed, same packing"),
    "arch": Param(str, "auto", choices=("cpu", "gpu", "auto"), doc="compute backend"),
    "precision": Param(str, "f64", choices=("f64", "f32"), doc="floating-point precision"),
    "engine": ENGINE,
    "domain": DOMAIN,
    "materials": ListOf(MATERIAL, min_items=1, unique="name", doc="contact materials"),
    "walls": ListOf(WALL, default=[], doc="rigid walls"),
    "particles": PARTICLES,
    "run": RUN,
    "smoke": Any(default={}, doc="overrides (dotted keys allowed) applied by --smoke for a reduced-size run"),
}, rules=[_resolve_material_references])


# --------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------

def _read_case_file(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CaseError("", f"cannot read the case file ({exc.strerror or exc})", str(path)) from None
    data = load_yaml(text, str(path))
    return {} if data is None else data


def _apply_smoke(data: Mapping) -> dict:
    smoke = data.get("smoke") or {}
    if not isinstance(smoke, Mapping):
        raise CaseError("smoke", f"expected a mapping of overrides, got {show(smoke)}")
    base = {key: value for key, value in data.items() if key != "smoke"}
    merged = deep_merge(base, smoke, origin="smoke")
    merged["smoke"] = copy.deepcopy(dict(smoke))
    return merged


def _resolve_relative_paths(case: dict, base_dir: Path) -> None:
    generator = case["particles"]["generator"]
    if generator["type"] == "file" and not os.path.isabs(generator["path"]):
        generator["path"] = str(base_dir / generator["path"])


def load_case(path_or_dict, overrides: Iterable[str] = (), smoke: bool = False) -> dict:
    """Read, override and validate a case; return the resolved dict.

    A mapping with a ``test:`` section is a lab case and follows
    :data:`tidem.io.lab_schema.LAB_CASE_SCHEMA`; any other, ``CASE_SCHEMA``.

    ``path_or_dict`` is a YAML file path or an already-parsed mapping.
    ``smoke=True`` merges the case's ``smoke:`` section first; ``overrides``
    (``"key.path=value"`` strings, as from ``--set``) are applied after it.
    Every problem raises ``CaseError`` naming the file and the key path.
    """
    if isinstance(path_or_dict, Mapping):
        source, base_dir, data = None, None, copy.deepcopy(dict(path_or_dict))
    else:
        path = Path(path_or_dict)
        source, base_dir, data = str(path), path.parent, _read_case_file(path)
    try:
        if not isinstance(data, Mapping):
            raise CaseError("", f"expected a mapping at the top level, got {show(data)}")
        if smoke:
            data = _apply_smoke(data)
        data = apply_overrides(data, overrides)
        lab = _is_lab_case(data)
        stability = _stability_schema(data)
        case = validate(_lab_schema() if lab else stability or CASE_SCHEMA, data)
    except CaseError as exc:
        raise exc.with_source(source) from None
    if base_dir is not None and stability is not None:
        _resolve_stability_paths(case, base_dir)
    elif base_dir is not None and not lab:
        _resolve_relative_paths(case, base_dir)
    return case


def _stability_schema(data):
    # a slope case (``slope:``) or a shaken dyke (``shaking:``): tidem.io.stability_schema
    from .stability_schema import DYKE_CASE_SCHEMA, SLOPE_CASE_SCHEMA, stability_kind

    return {"slope": SLOPE_CASE_SCHEMA, "dyke": DYKE_CASE_SCHEMA}.get(stability_kind(data))


def resolve_case_path(value, base_dir: Path | None):
    """A file named in a case: relative to the case file's folder when it is there,
    otherwise as given (relative to the working folder, where a ``--set`` value or a
    file written by an earlier command lies)."""
    if value is None or base_dir is None or os.path.isabs(value):
        return value
    return str(Path(base_dir) / value) if (Path(base_dir) / value).is_file() else str(value)


def _resolve_stability_paths(case: dict, base_dir: Path) -> None:
    """A material file, a phi(mu) table or a signal record named relative to the case file."""
    holders = [(case, "material_file")]
    if "strength_reduction" in case:
        holders.append((case["strength_reduction"], "phi_table"))
    if "shaking" in case:
        holders.append((case["shaking"]["signal"], "path"))
    for holder, key in holders:
        holder[key] = resolve_case_path(holder.get(key), base_dir)


def material_kwargs(material: dict) -> dict:
    """``World.add_material`` keywords of a resolved case material, plus ``name``.

    Every engine key of the material section is passed on, so keys the engine's
    materials gain (rolling resistance: ``rolling_friction``, ``rolling_stiffness``)
    need only their declaration in :data:`MATERIAL`."""
    # restitution is already resolved into damping_ratio; the law is chosen per World
    props = {k: v for k, v in material.items() if k not in ("restitution", "contact") and v is not None}
    if props.get("stiffness") == "modulus":
        props.pop("kn", None)
        props.pop("ks", None)
    return props


def _is_lab_case(data) -> bool:
    from .lab_schema import is_lab_case

    return is_lab_case(data)


def _lab_schema():
    # a lab case (a ``test:`` section) has its own format, built on this one's pieces
    from .lab_schema import LAB_CASE_SCHEMA

    return LAB_CASE_SCHEMA
