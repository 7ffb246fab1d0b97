"""The lab-test case format: a specimen, a test and its outputs, declared once.

A lab case has a ``test:`` section instead of ``walls``/``particles``/``run``:
``specimen`` says how the sample is made (shape, size, size distribution,
porosity or count, densification method and recipe), ``test`` which test runs
on it and with which parameters, ``output`` how often it is recorded.  The
materials are the engine's (:data:`tidem.io.case_schema.MATERIAL`): keys the
engine's materials gain there (e.g. rolling resistance) reach lab cases too.

Each test parameter is declared here with its unit, default, bounds and doc; the
runner (:mod:`tidem.lab.cases`) hands the keys of ``test`` to the test's class
under the same names (``membrane``, ``S_L`` and ``U_a`` under their long names),
so validation, the generated reference and the run agree.  Defaults equal the
classes' own (a unit test compares them).
"""

from __future__ import annotations

import difflib

from .case_schema import MATERIAL, PSD
from .schema import (
    NON_NEGATIVE, POSITIVE, Any, CaseError, Context, ListOf, Open, Param, Section,
    Union, Vector, exactly_one_of, show,
)

__all__ = ["LAB_CASE_SCHEMA", "BREAKAGE", "LAB_TESTS", "OneOrMany", "is_lab_case", "TEST_SHAPES"]

LAB_TESTS = ("biaxial", "triaxial", "triaxial_cube", "oedometer", "cyclic_triaxial")

# the specimen shapes each test accepts; the first is the default
TEST_SHAPES = {"biaxial": ("box",), "triaxial": ("cylinder",), "triaxial_cube": ("box",),
               "oedometer": ("cylinder", "box"), "cyclic_triaxial": ("cylinder", "box")}


def is_lab_case(data) -> bool:
    """A mapping with a ``test:`` section is a lab case."""
    return isinstance(data, dict) and "test" in data


class OneOrMany(ListOf):
    """A list of numbers that may be written as one number (``sigma3: 100e3`` is
    ``sigma3: [100e3]``); resolved, it is always a list."""

    def validate(self, value, path: str, ctx: Context):
        if value is not None and not isinstance(value, (list, tuple)):
            value = [value]
        return super().validate(value, path, ctx)

    def expected(self) -> str:
        return f"{self.item.expected()} or a list of them"

    def type_name(self) -> str:
        return f"{self.item.type_name()} or list"


def _child(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# --------------------------------------------------------------------------
# Rules
# --------------------------------------------------------------------------

def _increasing_pair(key: str):
    def rule(values: dict, path: str, ctx: Context) -> None:
        pair = values.get(key)
        if pair is not None and not 0 < pair[0] < pair[1]:
            raise CaseError(_child(path, key), f"{show(pair)} must be [a, b] with 0 < a < b")
    return rule


def _q_range(values: dict, path: str, ctx: Context) -> None:
    q_min, q_max = values["q_min"], values["q_max"]
    if (q_min is None) != (q_max is None):
        given = "q_min" if q_min is not None else "q_max"
        raise CaseError(_child(path, given), "give both q_min and q_max, or neither")
    if q_min is not None and not q_min < q_max:
        raise CaseError(_child(path, "q_max"), f"{show(q_max)} must be greater than q_min {show(q_min)}")


def _unload_before_the_end(values: dict, path: str, ctx: Context) -> None:
    at = values.get("unload_at")
    if at is not None and not at < values["max_strain"]:
        raise CaseError(_child(path, "unload_at"),
                        f"{show(at)} must be below max_strain {show(values['max_strain'])}")


def _resolve_material_names(values: dict, path: str, ctx: Context) -> None:
    names = [m["name"] for m in values["materials"]]
    specimen = values["specimen"]
    for key, default in (("material", names[0]), ("wall_material", None)):
        name = specimen[key]
        if name is None:
            specimen[key] = default
        elif name not in names:
            close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
            raise CaseError(f"specimen.{key}", f"unknown material {name!r}; defined: {', '.join(names)}"
                            + (f"; did you mean {close[0]!r}?" if close else ""))
    if specimen["wall_material"] is not None and specimen["wall_material"] == specimen["material"]:
        raise CaseError("specimen.wall_material", "names the particles' material; the walls need "
                                                  "their own (or leave it unset)")


def _specimen_fits_test(values: dict, path: str, ctx: Context) -> None:
    """Shape from the test when ``auto``; the size has one entry per axis (box) or is
    [diameter, height] (cylinder)."""
    kind, specimen = values["test"]["type"], values["specimen"]
    shapes = TEST_SHAPES[kind]
    if values["dim"] == 2:
        shapes = tuple(s for s in shapes if s == "box")
    if specimen["shape"] == "auto":
        specimen["shape"] = shapes[0]
    elif specimen["shape"] not in shapes:
        raise CaseError("specimen.shape", f"{specimen['shape']!r} does not suit a {kind} test "
                                          f"in {values['dim']}D; allowed: {', '.join(shapes)}")
    size = specimen["size"]
    want = values["dim"] if specimen["shape"] == "box" else 2
    what = (f"{want} edge lengths (x, y{', z' if want == 3 else ''}; the last axis is axial)"
            if specimen["shape"] == "box" else "[diameter, height]")
    if len(size) != want:
        raise CaseError("specimen.size", f"a {specimen['shape']} needs {what}, got {show(size)}")


# --------------------------------------------------------------------------
# Declarations
# --------------------------------------------------------------------------

LAB_ENGINE = Section({
    "local_damping": Param(float, 0.7, bounds=(0, Open(1)),
                           doc="local (non-viscous) damping, as in PFC; 0.7 for quasi-static tests"),
    "dt_safety": Param(float, 0.2, bounds=(Open(0), 1),
                       doc="time step as a fraction of the critical one"),
}, doc="time integration and damping (gravity is off in lab tests)")

SPECIMEN = Section({
    "shape": Param(str, "auto", choices=("auto", "box", "cylinder"),
                   doc="box (2D: four lines; 3D: six planes) or cylinder (3D: a lateral wall "
                       "between two platens); auto = the test's usual cell"),
    "size": Vector(None, bounds=POSITIVE, unit="m",
                   doc="box: an edge length per axis, the last axis axial; cylinder: [diameter, height]"),
    "psd": PSD,
    "porosity": Param(float, None, bounds=(Open(0), Open(1)),
                      doc="porosity to densify to (instead of count)"),
    "count": Param(int, None, bounds=(1, None),
                   doc="number of particles (instead of porosity): the porosity is then "
                       "1 - count x mean particle volume / specimen volume"),
    "method": Param(str, "expansion", choices=("expansion", "contraction"),
                    doc="densification: radius expansion, or contraction of a loose cloud "
                        "(seed 003 §2.3; a cylinder is filled as a cuboid and mapped into it)"),
    "recipe": Param(str, "dense", choices=("dense", "loose"),
                    doc="dense: frictionless while densifying and consolidating; loose: with "
                        "the material's friction"),
    "stress": Param(float, None, bounds=POSITIVE, unit="Pa",
                    doc="isotropic consolidation stress of preparation; unset = the test's "
                        "confining pressure (oedometer: its first stage)"),
    "tol": Param(float, 0.005, bounds=(Open(0), Open(1)),
                 doc="consolidation done when every wall holds the stress within this "
                     "(relative; seed 003: 0.5 %)"),
    "relax_steps": Param(int, 300, bounds=(1, None),
                         doc="steps after each densification increment (at most 5 % each)"),
    "max_steps": Param(int, 200_000, bounds=(1, None),
                       doc="limit of each consolidation (an error if it does not finish)"),
    "material": Param(str, None, doc="the particles' material; unset = the first"),
    "wall_material": Param(str, None,
                           doc="the walls' material; unset = frictionless walls of the "
                               "particles' stiffness"),
}, doc="the sample: its cell, particles and preparation (tidem.generate.prep)",
    rules=[exactly_one_of("count", "porosity")])


def _sigma3() -> OneOrMany:
    return OneOrMany(Param(float, bounds=POSITIVE), min_items=1, unit="Pa",
                     doc="confining pressure; a list runs one test per pressure and plots them together")


def _strain_rate(doc: str = "axial strain rate; auto = the rate of inertial_number at sigma3") -> Param:
    return Param(float, "auto", bounds=POSITIVE, keywords=("auto",), unit="1/s", doc=doc)


_INERTIAL = Param(float, 1e-3, bounds=POSITIVE,
                  doc="inertial number I = rate d sqrt(rho / p) (seed 003 §2.3) that sets an auto "
                      "strain rate; quasi-static for I << 1e-3")
_CHECK_EVERY = Param(int, 50, bounds=(1, None), doc="steps between the checks of a phase's end")
_TOL = Param(float, 0.005, bounds=(Open(0), Open(1)),
             doc="the test's own consolidation (and stage) tolerance on the wall stresses")
_CONSOLIDATION_STEPS = Param(int, 200_000, bounds=(1, None), doc="limit of the test's consolidation phase")
_SERVO_CAP = Param(float, None, bounds=POSITIVE, unit="m/s",
                   doc="speed limit of the servo walls; unset = the speed of inertial number 1e-3")


def _compression_fields() -> dict:
    """Keys of strain-controlled compression (tidem.lab.biaxial.AxialCompression)."""
    return {
        "sigma3": _sigma3(),
        "strain_rate": _strain_rate(),
        "inertial_number": _INERTIAL,
        "max_strain": Param(float, 0.1, bounds=(Open(0), Open(1)), doc="axial strain at which shearing stops"),
        "peak_drop": Param(float, None, bounds=(Open(0), Open(1)),
                           doc="also stop once the stress ratio fell this fraction below its peak"),
        "post_peak_strain": Param(float, None, bounds=POSITIVE,
                                  doc="also stop this much axial strain after the peak"),
        "ramp_steps": Param(int, 0, bounds=NON_NEGATIVE, doc="steps over which the platens reach their speed"),
        "check_every": _CHECK_EVERY,
        "tol": _TOL,
        "consolidation_steps": _CONSOLIDATION_STEPS,
        "servo_cap": _SERVO_CAP,
        "quasi_static_I": Param(float, 1e-3, bounds=POSITIVE,
                                doc="rows below this inertial number count for the Love-Weber check"),
    }


_MEMBRANE = Param(float, None, bounds=POSITIVE,
                  doc="lateral wall contact stiffness as a fraction of the platens' (seed 003: 0.05, "
                      "a flexible membrane); unset = rigid")


def _triaxial_fields() -> dict:
    return {
        **_compression_fields(),
        "membrane": _MEMBRANE,
        "platens": Param(str, "both", choices=("both", "top"),
                         doc="both platens move at half the speed, or only the top one"),
        "unload_at": Param(float, None, bounds=(Open(0), Open(1)),
                           doc="axial strain at which to unload and reload (seed 001 §4.3)"),
        "unload_to": Param(float, None, bounds=NON_NEGATIVE, unit="Pa",
                           doc="axial stress to unload to; unset = sigma3 (q = 0)"),
        "unload_rate": Param(float, None, bounds=POSITIVE, unit="1/s",
                             doc="strain rate of the unloading; unset = the loading's"),
    }


TEST = Union({
    "biaxial": Section({**_compression_fields(), "membrane": _MEMBRANE}, dims=(2,),
                       doc="biaxial compression: lateral lines servoed to sigma3, platens strain-controlled "
                           "(tidem.lab.biaxial.Biaxial)"),
    "triaxial": Section(_triaxial_fields(), dims=(3,), rules=[_unload_before_the_end],
                        doc="triaxial compression of a cylinder, lateral wall servoed radially to sigma3 "
                            "(tidem.lab.triaxial.Triaxial)"),
    "triaxial_cube": Section(_triaxial_fields(), dims=(3,), rules=[_unload_before_the_end],
                             doc="triaxial compression of a cube in six walls, four servoed to sigma3 "
                                 "(seed 002; tidem.lab.triaxial.Triaxial)"),
    "oedometer": Section({
        "stages": ListOf(Param(float, bounds=POSITIVE), min_items=1, unit="Pa",
                         default=[100e3, 200e3, 400e3, 800e3, 400e3, 100e3, 400e3, 1600e3],
                         doc="vertical stresses applied in turn by the top platen's servo"),
        "tol": _TOL,
        "settle_I": Param(float, 1e-5, bounds=POSITIVE,
                          doc="a stage is settled when the platen strain rate's inertial number is below this"),
        "hold_checks": Param(int, 3, bounds=(1, None), doc="checks in a row a stage must stay settled"),
        "stage_steps": Param(int, 200_000, bounds=(1, None), doc="step limit of each stage"),
        "on_limit": Param(str, "next", choices=("next", "error"),
                          doc="at a stage's step limit: go on to the next stage, or stop with an error"),
        "es_range": Vector(2, default=None, bounds=POSITIVE, unit="Pa",
                           doc="[sigma_a, sigma_b] of the constrained modulus Es; unset = the last two "
                               "stresses of the first loading"),
        "check_every": _CHECK_EVERY,
        "servo_cap": _SERVO_CAP,
    }, rules=[_increasing_pair("es_range")],
        doc="confined compression: rigid ring, top platen stress-controlled through stages "
            "(tidem.lab.oedometer.Oedometer)"),
    "cyclic_triaxial": Section({
        "pressure": Param(float, bounds=POSITIVE, unit="Pa", doc="confining pressure P"),
        "S_L": Param(float, 0.7, bounds=(Open(0), 1), doc="stress level: q_max = S_L q_peak (seed 003)"),
        "U_a": Param(float, 0.5, bounds=(Open(0), 1), doc="amplitude: q_min = (1 - U_a) q_max (seed 003)"),
        "cycles": Param(int, 50, bounds=(1, None), doc="number of load-unload cycles N"),
        "q_peak": Param(float, None, bounds=POSITIVE, unit="Pa",
                        doc="monotonic peak deviator at P; unset = measured by a triaxial test on a copy"),
        "q_min": Param(float, None, bounds=NON_NEGATIVE, unit="Pa", doc="lower deviator (with q_max: instead of S_L, U_a)"),
        "q_max": Param(float, None, bounds=POSITIVE, unit="Pa", doc="upper deviator (with q_min)"),
        "half_cycle_steps": Param(int, 0, bounds=NON_NEGATIVE,
                                  doc="steps of the linear ramp of q between reversals; 0 = jump (the servo cap sets the pace)"),
        "hold_checks": Param(int, 2, bounds=(1, None), doc="checks the platen must hold a reversal stress"),
        "half_cycle_limit": Param(int, 200_000, bounds=(1, None), doc="step limit of one half cycle"),
        "max_strain": Param(float, 0.2, bounds=(Open(0), Open(1)),
                            doc="the test stops (failed) when the axial strain passes this"),
        "strain_rate": _strain_rate("strain rate of the monotonic reference test; auto = the rate "
                                    "of inertial_number at P"),
        "inertial_number": Param(float, 1e-4, bounds=POSITIVE,
                                 doc="inertial number that sets an auto reference strain rate"),
        "reference_max_strain": Param(float, 0.15, bounds=(Open(0), Open(1)),
                                      doc="the reference test stops at this axial strain"),
        "reference_post_peak_strain": Param(float, 0.02, bounds=POSITIVE,
                                            doc="or this much strain after its peak"),
        "membrane": _MEMBRANE,
        "check_every": _CHECK_EVERY,
        "tol": _TOL,
        "consolidation_steps": _CONSOLIDATION_STEPS,
        "servo_cap": _SERVO_CAP,
    }, dims=(3,), rules=[_q_range],
        doc="cyclic triaxial loading between q_min and q_max at constant P "
            "(seed 003 §2.4; tidem.lab.cyclic.Cyclic)"),
}, doc="the lab test")

BREAKAGE = Section({
    "model": Param(str, "none", choices=("none", "frm"),
                   doc="none: unbreakable particles; frm: Weibull fragment replacement by the "
                       "Apollonian set (seed 003 §2.2; tidem.breakage.frm)"),
    "m": Param(float, 2.65, bounds=POSITIVE, doc="Weibull modulus (seed 003 Table 1: 2.65)"),
    "sigma0": Param(float, 12.0e6, bounds=POSITIVE, unit="Pa",
                    doc="characteristic strength: 37 % of particles of size d0 survive this "
                        "octahedral shear stress (seed 003 eq. 6; Table 1: 12 MPa)"),
    "d0": Param(float, 0.028, bounds=POSITIVE, unit="m",
                doc="diameter of the characteristic strength (seed 003 Table 1: 28 mm)"),
    "n_d": Param(float, 3.0, bounds=NON_NEGATIVE,
                 doc="size-effect exponent: strength ~ d^(-n_d / m) (3: McDowell & Bolton's volume effect)"),
    "d_min": Param(float, 0.0, bounds=NON_NEGATIVE, unit="m",
                   doc="smallest breakable diameter (seed 003: 8 mm)"),
    "check_every": Param(int, 50, bounds=(1, None), doc="steps between the particle stress checks"),
    "expand_stages": Param(int, 4, bounds=(1, None),
                           doc="steps in which the fragments grow to the parent's mass (seed 003: 4)"),
    "expand_interval": Param(int, 20, bounds=(1, None), doc="time steps between growth stages"),
    "relax_steps": Param(int, 100, bounds=NON_NEGATIVE,
                         doc="time steps of relaxation after the last stage, before the velocity clamp"),
    "clamp_speed": Param(float, None, bounds=POSITIVE, unit="m/s",
                         doc="fragments faster than this are stopped; unset = twice the larger of the "
                             "parent's speed and the rms speed"),
    "reserve": Param(float, 2.0, bounds=(1, None),
                     doc="room for this multiple of the particle count made when breakage starts"),
}, doc="crushable particles (tidem.breakage); B_m, B_r and Einav's B_r* are reported per run")


OUTPUT = Section({
    "history_every": Param(int, 200, bounds=(1, None), doc="steps between history rows"),
    "snapshot_every": Param(int, 0, bounds=NON_NEGATIVE, doc="steps between snapshots; 0 = the end of each phase only"),
    "snapshot_field": Param(str, "speed", choices=("speed", "contacts", "radius", "generation"),
                            doc="colouring of snapshots (generation: of the fragments, with breakage)"),
    "snapshots": Param(bool, True, doc="write PNG snapshots"),
    "plots": Param(bool, True, doc="write the test's plots (needs matplotlib)"),
}, doc="what is recorded")

LAB_CASE_SCHEMA = Section({
    "name": Param(str, doc="case name"),
    "dim": Param(int, 3, choices=(2, 3), doc="2 = disks (biaxial, oedometer), 3 = spheres"),
    "seed": Param(int, 0, bounds=NON_NEGATIVE, doc="random seed of the packing"),
    "arch": Param(str, "auto", choices=("cpu", "gpu", "auto"), doc="compute backend"),
    "engine": LAB_ENGINE,
    "materials": ListOf(MATERIAL, min_items=1, unique="name",
                        doc="contact materials (the particles', optionally the walls')"),
    "specimen": SPECIMEN,
    "test": TEST,
    "breakage": BREAKAGE,
    "output": OUTPUT,
    "smoke": Any(default={}, doc="overrides (dotted keys allowed) applied by --smoke for a reduced-size run"),
}, rules=[_resolve_material_names, _specimen_fits_test])

