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
    NON_NEGATIVE, POSITIVE, Any, CaseError, Context, ListOf, Node, Open, Param, Section,
    Union, Vector, exactly_one_of, show,
)

__all__ = ["LAB_CASE_SCHEMA", "BREAKAGE", "LAB_TESTS", "OWN_SPECIMENS", "OneOrMany", "Optional",
           "is_lab_case", "TEST_SHAPES"]

LAB_TESTS = ("biaxial", "triaxial", "triaxial_cube", "oedometer", "cyclic_triaxial", "crushing",
             "particle_crushing")
# tests that make their own specimens (no specimen: section)
OWN_SPECIMENS = ("crushing", "particle_crushing")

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


def _both_or_neither(a: str, b: str):
    def rule(values: dict, path: str, ctx: Context) -> None:
        if (values[a] is None) != (values[b] is None):
            raise CaseError(_child(path, a if values[a] is None else b), f"give both {a} and {b}, or neither")
    return rule


class Optional(Node):
    """A section that may be left out (then None); rules of the enclosing section
    say when it is needed."""

    default = None

    def __init__(self, node: Node):
        self.node, self.doc = node, node.doc

    def validate(self, value, path: str, ctx: Context):
        return None if value is None else self.node.validate(value, path, ctx)

    def default_value(self, ctx: Context, path: str = ""):
        return None

    def expected(self) -> str:
        return self.node.expected()

    def type_name(self) -> str:
        return self.node.type_name()

    def doc_rows(self, path: str) -> list:
        return self.node.doc_rows(path)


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


def _specimen_for_the_test(values: dict, path: str, ctx: Context) -> None:
    """Every test but those that make their own specimens needs ``specimen:``."""
    kind, given = values["test"]["type"], values["specimen"] is not None
    if kind == "particle_crushing" and values["breakage"]["model"] != "frm":
        raise CaseError("breakage.model", "a particle_crushing test crushes particles that break by "
                                          "fragment replacement: set breakage.model: frm")
    if kind in OWN_SPECIMENS and given:
        raise CaseError("specimen", f"a {kind} test makes its own specimens (test.sizes, "
                                    "test.cluster); leave specimen out")
    if kind not in OWN_SPECIMENS and not given:
        raise CaseError("specimen", f"required key missing; expected {SPECIMEN.expected()}")


def _resolve_material_names(values: dict, path: str, ctx: Context) -> None:
    names = [m["name"] for m in values["materials"]]
    if values["specimen"] is None:    # a test with its own specimens names them in test:
        keys = ("material", "platen_material") if "platen_material" in values["test"] else ("material",)
        _name_materials(values["test"], "test", keys, names)
        return
    specimen = values["specimen"]
    _name_materials(specimen, "specimen", ("material", "wall_material"), names)
    if specimen["wall_material"] is not None and specimen["wall_material"] == specimen["material"]:
        raise CaseError("specimen.wall_material", "names the particles' material; the walls need "
                                                  "their own (or leave it unset)")


def _name_materials(section: dict, path: str, keys: tuple, names: list) -> None:
    """The particles' material (``keys[0]``, unset = the first) and the walls'
    (``keys[1]``, may stay unset) of ``section`` must be defined materials."""
    for key, default in zip(keys, (names[0], None)):
        name = section[key]
        if name is None:
            section[key] = default
        elif name not in names:
            close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
            raise CaseError(f"{path}.{key}", f"unknown material {name!r}; defined: {', '.join(names)}"
                            + (f"; did you mean {close[0]!r}?" if close else ""))


def _specimen_fits_test(values: dict, path: str, ctx: Context) -> None:
    """Shape from the test when ``auto``; the size has one entry per axis (box) or is
    [diameter, height] (cylinder)."""
    kind, specimen = values["test"]["type"], values["specimen"]
    if specimen is None:
        return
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

# shapes of angular clumps (tidem.generate.clumps.angular): 2D polygons, 3D polyhedra
ANGULAR_SHAPES = {2: ("triangle", "square", "pentagon", "hexagon"),
                  3: ("tetrahedron", "octahedron", "cube")}

# bonded crushable clusters (tidem.breakage.clusters): the crushing test's specimens and
# the grains of a sample (specimen.grains: {type: cluster})
def _cluster_fields() -> dict:
    return {
        "kind": Param(str, "polygon", choices=("compact4", "compact5", "ellipse", "polygon"),
                      doc="template: seed 004 Fig. 3's 4- or 5-element shapes, or a packing "
                          "clipped to an ellipse or a random convex polygon (polyhedron)"),
        "elements": Param(int, 12, bounds=(2, None), doc="elements of a generated (ellipse, polygon) cluster"),
        "templates": Param(int, 1, bounds=(1, None),
                           doc="different generated templates, used in turn (same at every size)"),
        "jitter": Param(float, 0.1, bounds=(0, Open(0.5)),
                        doc="element radii shrunk by up to this fraction at random (breaks the "
                            "lattice's symmetry, so a cluster breaks by its geometry, not by round-off)"),
        "aspect": Param(float, 1.0, bounds=(1, None), doc="elongation of the ellipse or polygon"),
        "vertices": Param(int, 7, bounds=(3, None), doc="corners of a polygon (polyhedron: points of its hull)"),
    }


CLUSTER_BOND = Section({
    "modulus": Param(float, bounds=POSITIVE, unit="Pa",
                     doc="bond modulus E_b: kn = E_b / (R1 + R2) per unit area"),
    "tensile_strength": Param(float, bounds=POSITIVE, unit="Pa",
                              doc="sigma_ref: tensile strength of the bonds of a cluster of size d_ref "
                                  "(with marsal: the first guess)"),
    "d_ref": Param(float, 0.05, bounds=POSITIVE, unit="m", doc="reference size of the strength law"),
    "size_exponent": Param(float, 0.0,
                           doc="beta of sigma_c = sigma_ref (d / d_ref)^beta (with marsal: found)"),
    "cohesion_ratio": Param(float, 1.0, bounds=POSITIVE, doc="bond cohesion / tensile strength"),
    "friction_angle": Param(float, 0.0, bounds=(0, Open(90)), unit="deg", doc="bond friction angle"),
    "stiffness_ratio": Param(float, 1.0, bounds=POSITIVE, doc="kn / ks of the bonds"),
    "radius_multiplier": Param(float, 1.0, bounds=POSITIVE, doc="bond radius / smaller element radius"),
    "gap": Param(float, None, bounds=NON_NEGATIVE,
                 doc="pairs within this fraction of the smaller radius are bonded; "
                     "unset = enough for the jitter"),
}, doc="parallel bonds within each cluster (tidem.breakage.clusters.BondLaw)")


GRAINS = Union({
    "elongated": Section({
        "aspect_ratio": Param(float, 2.0, bounds=(1, None), doc="length / width of the clump"),
        "pebbles": Param(int, 2, bounds=(1, None),
                         doc="equal pebbles on a line spanning the length (at least the aspect "
                             "ratio, so that they touch)"),
    }, doc="rigid clumps of equal pebbles on a line (tidem.generate.clumps.elongated)"),
    "angular": Section({
        "shape": Param(str, None, choices=ANGULAR_SHAPES[2] + ANGULAR_SHAPES[3],
                       doc="2D: a polygon; 3D: a polyhedron; unset = triangle / tetrahedron"),
        "core_radius": Param(float, 0.55, bounds=(Open(0), 1), doc="core pebble radius / bounding radius"),
        "vertex_radius": Param(float, 0.35, bounds=(Open(0), Open(1)),
                               doc="vertex pebble radius / bounding radius"),
        "irregularity": Param(float, 0.0, bounds=(0, Open(1)),
                              doc="random jitter of the vertices (fraction of their spacing)"),
        "seed": Param(int, None, bounds=NON_NEGATIVE, doc="seed of the irregularity"),
    }, doc="a core pebble with pebbles at the vertices of a polygon / polyhedron "
           "(tidem.generate.clumps.angular)"),
    "cluster": Section({**_cluster_fields(), "bond": CLUSTER_BOND},
                       doc="crushable grains: clusters of disks (spheres) held by parallel bonds "
                           "(seed 004 §2.2; tidem.breakage.clusters), turned at random; the psd "
                           "gives their circumscribed radii"),
}, default=None, doc="grain shape: unset = disks (2D) / spheres (3D); else rigid clumps of "
                     "pebbles of this template, one per grain, the psd giving their "
                     "equivalent radii (of the disk / sphere of a clump's area / volume)")

SPECIMEN = Section({
    "shape": Param(str, "auto", choices=("auto", "box", "cylinder"),
                   doc="box (2D: four lines; 3D: six planes) or cylinder (3D: a lateral wall "
                       "between two platens); auto = the test's usual cell"),
    "size": Vector(None, bounds=POSITIVE, unit="m",
                   doc="box: an edge length per axis, the last axis axial; cylinder: [diameter, height]"),
    "psd": PSD,
    "grains": GRAINS,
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


def _clumps_fit_specimen(values: dict, path: str, ctx: Context) -> None:
    """Clumps: a box (tidem.generate.prep.random_box_clump_sample), densified by
    contraction (a clump cannot grow), an angular shape of the case's dimension."""
    specimen = values["specimen"]
    grains = None if specimen is None else specimen["grains"]   # a crushing test has none
    if grains is None:
        return
    if specimen["shape"] != "box":
        raise CaseError("specimen.grains", f"clumps are placed in box specimens only, not a "
                                           f"{specimen['shape']}")
    if specimen["method"] != "contraction":
        raise CaseError("specimen.method", "clumps cannot grow: a clumped sample is densified by "
                                           "contraction (method: contraction)")
    shape = grains.get("shape")
    if grains["type"] == "angular" and shape is not None and shape not in ANGULAR_SHAPES[values["dim"]]:
        raise CaseError("specimen.grains.shape", f"{shape!r} is not a {values['dim']}D shape; allowed: "
                                                 f"{', '.join(ANGULAR_SHAPES[values['dim']])}")
    if grains["type"] == "elongated" and grains["pebbles"] < grains["aspect_ratio"]:
        raise CaseError("specimen.grains.pebbles", f"{grains['pebbles']} pebbles do not touch at "
                                                   f"aspect ratio {grains['aspect_ratio']:g}; use at "
                                                   "least the aspect ratio")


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
                   doc="speed limit of the servo walls; unset = the speed of inertial number 1e-3 "
                       "(the side walls in a compression test's shear: 4 times the axial "
                       "strain rate if faster)")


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
    "crushing": Section({
        "sizes": OneOrMany(Param(float, bounds=POSITIVE), min_items=1, unit="m",
                           default=[0.025, 0.05, 0.1],
                           doc="stone sizes d (circumscribed diameters); Marsal's: 2.5, 5 and 10 cm"),
        "per_size": Param(int, 1, bounds=(1, None), doc="clusters crushed at each size"),
        "cluster": Section({**_cluster_fields(),
                            "rotate": Param(bool, False, doc="turn every cluster at random (else all "
                                                             "alike, as templates)")},
                           doc="the clusters (tidem.breakage.clusters)"),
        "bond": CLUSTER_BOND,
        "marsal": Section({
            "eta": Param(float, None, bounds=POSITIVE, doc="eta of P = eta d^lambda (P in N, d in m)"),
            "exponent": Param(float, None, bounds=(Open(0), None), doc="lambda (Marsal: 1.2 to 1.8)"),
            "tol_exponent": Param(float, 0.02, bounds=POSITIVE, doc="calibration done when lambda is within this"),
            "tol_eta": Param(float, 0.05, bounds=POSITIVE, doc="... and eta within this fraction"),
            "max_rounds": Param(int, 6, bounds=(1, None), doc="crushing rounds at most"),
        }, doc="calibrate the bond strength on Marsal's law (seed 004 eq. 1) when eta and "
               "exponent are given (tidem.breakage.marsal)", rules=[_both_or_neither("eta", "exponent")]),
        "three_stones": Param(bool, False, doc="Marsal's test: three stones of a size between one pair "
                                               "of platens, the load given per stone"),
        "thickness": Param(str, "size", choices=("size", "unit"),
                           doc="2D: disks as slabs as thick as the stone (loads in N), or per metre (N/m)"),
        "speed_ratio": Param(float, 2e-4, bounds=POSITIVE,
                             doc="closing speed / wave speed (element diameter per critical time step)"),
        "drop": Param(float, 0.3, bounds=(Open(0), Open(1)),
                      doc="a major drop: the load falls this fraction below its peak"),
        "min_load": Param(float, 0.0, bounds=NON_NEGATIVE, unit="N", doc="peaks below this do not count"),
        "min_strain": Param(float, 1e-3, bounds=(0, Open(1)),
                            doc="peaks before the platens closed this fraction of the height do not count"),
        "max_strain": Param(float, 0.5, bounds=(Open(0), Open(1)), doc="a station stops after closing this"),
        "after_crush": Param(float, 0.0, bounds=(0, Open(1)),
                             doc="or this fraction of the height after its specimen crushed (to see fragments)"),
        "sample_every": Param(int, 20, bounds=(1, None), doc="steps between load samples"),
        "material": Param(str, None, doc="the clusters' material; unset = the first"),
        "platen_material": Param(str, None, doc="the platens' material; unset = the clusters'"),
    }, doc="single-particle crushing of bonded clusters between platens, with Marsal "
           "calibration (tidem.lab.crushing, tidem.breakage)"),
    "particle_crushing": Section({
        "sizes": OneOrMany(Param(float, bounds=POSITIVE), min_items=1, unit="m", default=[0.01, 0.02],
                           doc="particle diameters; two or more give the size effect"),
        "per_size": Param(int, 200, bounds=(1, None), doc="particles crushed at each size"),
        "load_step": Param(float, 0.004, bounds=(Open(0), Open(1)),
                           doc="rise of q of the smallest particles between two stress checks, as a "
                               "fraction of their characteristic strength: the resolution of the "
                               "measured strengths (the platens close at the speed that gives it)"),
        "max_strain": Param(float, 0.2, bounds=(Open(0), Open(1)),
                            doc="a station stops after closing this fraction of its height"),
        "drop": Param(float, 0.3, bounds=(Open(0), Open(1)),
                      doc="a major drop of a particle's platen load (its crushing load)"),
        "sample_every": Param(int, 20, bounds=(1, None), doc="steps between load samples"),
        "remove_fragments": Param(bool, True,
                                  doc="remove the fragments as soon as they are made (the statistics "
                                      "are of the parents; kept, they are loaded on and break again)"),
        "material": Param(str, None, doc="the particles' (and platens') material; unset = the first"),
    }, dims=(3,), doc="single-particle crushing of many spheres with Weibull fragment replacement "
                      "(breakage.model: frm): survival curves, Weibull fits and the size effect "
                      "(tidem.lab.particle_crushing)"),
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
                           doc="stages in which the fragments grow towards the size of their mass (seed 003: 4)"),
    "expand_interval": Param(int, 20, bounds=(1, None), doc="time steps between growth stages"),
    "growth": Param(str, "free", choices=("free", "capped", "full"),
                    doc="free: each stage grows a fragment into the free space around it only (no new "
                        "overlap; the parent's mass is carried whatever size it reaches); full: to the "
                        "size of its mass whatever it overlaps; capped: into the free space plus "
                        "growth_overlap of its radius per stage (tidem.breakage.frm)"),
    "growth_overlap": Param(float, 0.02, bounds=NON_NEGATIVE,
                            doc="growth: capped: the overlap a stage may add, as a fraction of the "
                                "fragment's radius"),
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
    "snapshot_field": Param(str, "speed", choices=("speed", "contacts", "radius", "generation", "broken"),
                            doc="colouring of snapshots (generation: of the fragments, with breakage; "
                                "broken: 0 intact, 1 fragment of a broken cluster, 2 a loose element)"),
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
    "specimen": Optional(SPECIMEN),
    "test": TEST,
    "breakage": BREAKAGE,
    "output": OUTPUT,
    "smoke": Any(default={}, doc="overrides (dotted keys allowed) applied by --smoke for a reduced-size run"),
}, rules=[_specimen_for_the_test, _resolve_material_names, _specimen_fits_test, _clumps_fit_specimen])

