"""Case formats of a slope (``slope:`` section) and of a shaken dyke
(``shaking:`` section), declared once: validation, defaults and docs.

Both build a fill (``fill:``) of one material: ``material:`` (the engine's
material keys, :data:`tidem.io.case_schema.MATERIAL`) or ``material_file:``, a
material file written by ``tidem calibrate`` (:mod:`tidem.calibrate.material`).
The stability thresholds (``criteria:``) default to seed 004 §3.2-3.3's.
"""

from __future__ import annotations

from .case_schema import MATERIAL, PSD
from .schema import (
    NON_NEGATIVE, POSITIVE, Any, CaseError, Context, ListOf, Open, Param, Section, Vector,
)

__all__ = ["SLOPE_CASE_SCHEMA", "DYKE_CASE_SCHEMA", "stability_kind", "CRITERIA"]


def stability_kind(data) -> str | None:
    """"slope" for a mapping with a ``slope:`` section, "dyke" for one with
    ``shaking:``, else None."""
    if not isinstance(data, dict):
        return None
    if "shaking" in data:
        return "dyke"
    if "slope" in data:
        return "slope"
    return None


def _one_material(values: dict, path: str, ctx: Context) -> None:
    if (values["material"] is None) == (values["material_file"] is None):
        raise CaseError("material", "give material: (the keys of a material) or material_file: "
                                    "(a file written by tidem calibrate), exactly one")


FILL = Section({
    "width": Param(float, bounds=POSITIVE, unit="m", doc="width of the fill box"),
    "height": Param(float, bounds=POSITIVE, unit="m", doc="height of the fill box"),
    "psd": PSD,
    "porosity": Param(float, 0.18, bounds=(0.05, 0.6),
                      doc="porosity the radius expansion compacts the fill to (frictionless, "
                          "no gravity), before it settles under gravity"),
    "base": Param(str, "particles", choices=("particles", "wall"),
                  doc="a row of fixed base particles (seed 004's hard rock; shaking needs it) or a "
                      "rough line"),
    "base_radius": Param(float, None, bounds=POSITIVE, unit="m",
                         doc="radius of the base particles; unset = the PSD's mean"),
    "base_friction": Param(float, None, bounds=NON_NEGATIVE,
                           doc="friction of the base; unset = the material's"),
    "runout": Param(float, None, bounds=NON_NEGATIVE, unit="m",
                    doc="base beyond the front (room for debris); unset = the fill height"),
    "back_runout": Param(float, 0.0, bounds=NON_NEGATIVE, unit="m",
                         doc="base behind the back line (a dyke's upstream toe)"),
    "local_damping": Param(float, 0.7, bounds=(0, Open(1)),
                           doc="local damping while building and judging (quasi-static)"),
    "dt_safety": Param(float, 0.2, bounds=(Open(0), 1), doc="time step / critical time step"),
    "relax_steps": Param(int, 200, bounds=(1, None), doc="steps after each expansion increment"),
    "settle_steps": Param(int, 4000, bounds=(0, None),
                          doc="steps of settling under gravity after compaction and after carving"),
    "gravity": Param(float, 9.81, bounds=POSITIVE, unit="m/s^2", doc="|g|"),
}, doc="the fill: deposited in a box of lines, compacted, settled (tidem.stability.slope)")

CRITERIA = Section({
    "force_ratio": Param(float, 0.015, bounds=POSITIVE,
                         doc="a particle is unbalanced when |F + m g| > this |m g| (seed 004 eq. 2)"),
    "momentum_ratio": Param(float, 0.0005, bounds=POSITIVE,
                            doc="local momentum criterion m|v| < this m sqrt(2 g d_ref) (eq. 3)"),
    "energy_ratio": Param(float, 0.0005, bounds=POSITIVE,
                          doc="local energy criterion |m g . dx| < this m g d_ref (§3.2)"),
    "d_ref_fraction": Param(float, 0.1, bounds=POSITIVE, doc="d_ref / particle diameter (eq. 3)"),
    "shallow_layers": Param(float, 5.0, bounds=POSITIVE,
                            doc="shallow layer thickness in largest diameters (§3.3)"),
    "shallow_mass_ratio": Param(float, 0.03, bounds=POSITIVE,
                                doc="stable: unbalanced mass below this fraction of the shallow "
                                    "layer's (§3.3)"),
    "momentum_variation": Param(float, 4e-4, bounds=POSITIVE,
                                doc="stable: momentum ratio changes less than this over the window"),
    "window_steps": Param(int, 50_000, bounds=(1, None),
                          doc="the window of the momentum variation (§3.3: 50,000 cycles)"),
    "failure_momentum_ratio": Param(float, 0.01, bounds=POSITIVE,
                                    doc="a fill whose momentum ratio is above this still moves"),
    "failure_displacement": Param(float, 1.0, bounds=POSITIVE,
                                  doc="moved this many largest diameters: displaced"),
    "failed_mass_ratio": Param(float, 0.05, bounds=POSITIVE,
                               doc="failed: displaced mass above this fraction of the shallow layer's"),
}, doc="thresholds of the stability criteria (tidem.stability.criteria)")

JUDGE = Section({
    "max_steps": Param(int, 100_000, bounds=(1, None), doc="steps the fill is cycled at most"),
    "check_every": Param(int, 500, bounds=(1, None), doc="steps between evaluations (a CSV row each)"),
    "release": Param(str, "instant", choices=("instant", "gradual"),
                     doc="retaining lines removed at once, or moved away at release_speed"),
    "release_speed": Param(float, None, bounds=POSITIVE, unit="m/s", doc="speed of a gradual release"),
}, doc="cycling after the walls are removed")


def _gradual_speed(values: dict, path: str, ctx: Context) -> None:
    if values["release"] == "gradual" and values["release_speed"] is None:
        raise CaseError(f"{path}.release_speed", "required with release: gradual")


JUDGE.rules = (_gradual_speed,)


def _profile_or_angle(values: dict, path: str, ctx: Context) -> None:
    if values["profile"] is not None:
        pts = values["profile"]
        if any(len(p) != 2 for p in pts) or any(b[0] < a[0] for a, b in zip(pts, pts[1:])):
            raise CaseError("slope.profile", "a list of [x, y] points with x not decreasing")
        return
    if values["angle"] is None or values["height"] is None:
        raise CaseError("slope.angle", "give angle and height (or a profile)")


SLOPE = Section({
    "height": Param(float, None, bounds=POSITIVE, unit="m", doc="slope height H"),
    "angle": Param(float, None, bounds=(Open(0), 90), unit="deg", doc="slope angle beta"),
    "crest_x": Param(float, None, bounds=NON_NEGATIVE, unit="m",
                     doc="x of the crest; unset = the face's toe at the fill's front"),
    "profile": ListOf(Vector(2), default=None, min_items=2, unit="m",
                      doc="the surface as a polyline of [x, y] points (instead of height, angle)"),
}, doc="the slope carved out of the fill, descending towards +x", rules=[_profile_or_angle])

STRENGTH = Section({
    "enabled": Param(bool, False, doc="find the factor of safety by strength reduction"),
    "mode": Param(str, "bulk", choices=("bulk", "contact"),
                  doc="bulk: trial F brings tan(phi) of the bulk friction angle to tan(phi) / F "
                      "through the table phi(mu) (the FoS of tan(phi)/tan(beta)); contact: the "
                      "contact friction mu / F"),
    "phi_table": Param(str, "measure",
                       doc="the table phi(mu): a JSON file of tidem.stability.bulk (e.g. written by "
                           "scripts/measure_phi_table.py) or the name of one in tidem/data/stability/ "
                           "(phi_of_mu_disks), or measure: biaxial tests of the fill's "
                           "material at its porosity and stress before the search; in contact mode "
                           "a table (not measure) adds the bulk equivalent of the FoS"),
    "phi_kind": Param(str, "peak", choices=("peak", "critical"),
                      doc="the bulk angle of the table used: the peak of each biaxial test or its "
                          "critical state (end of the test)"),
    "phi_frictions": ListOf(Param(float, bounds=NON_NEGATIVE), min_items=1,
                            default=[0.8, 0.5, 0.35, 0.25, 0.15, 0.08, 0.0],
                            doc="phi_table: measure: the contact frictions tested besides the "
                                "material's own (those below it; the reduction goes down to them)"),
    "phi_sample": Param(float, 12.0, bounds=POSITIVE,
                        doc="phi_table: measure: biaxial sample width in mean diameters (height "
                            "twice)"),
    "phi_max_strain": Param(float, 0.25, bounds=(Open(0), Open(1)),
                            doc="phi_table: measure: axial strain of each biaxial test"),
    "step": Param(float, 0.1, bounds=POSITIVE, doc="F grows by this each trial"),
    "max_factor": Param(float, 3.0, bounds=(Open(1), None), doc="largest F tried"),
    "refine": Param(int, 2, bounds=(0, None), doc="bisections of the bracket"),
    "trial_steps": Param(int, 20_000, bounds=(1, None), doc="steps of each trial at most"),
    "restart": Param(bool, False,
                     doc="every trial from the released slope (F = 1) instead of the last "
                         "trial's state (a face that ravels at each reduction is not flattened "
                         "trial after trial)"),
    "ramp_steps": Param(int, 0, bounds=(0, None),
                        doc="each trial lowers the strength gradually, from the state it starts "
                            "from to its own F, over this many steps (0: at once)"),
    "settle_steps": Param(int, 0, bounds=(0, None),
                          doc="then holds it this long before its displacements are measured: a "
                              "packing that settles to a new equilibrium is not failed, only one "
                              "that goes on moving"),
}, doc="factor of safety: strength divided by F stepwise until failure (tidem.stability.strength)")

OUTPUT = Section({
    "plots": Param(bool, True, doc="write the PNGs (the fill, the momentum-ratio history, ...)"),
}, doc="what is written")

_COMMON = {
    "name": Param(str, doc="case name"),
    "dim": Param(int, 2, choices=(2,), doc="2 = disks (the only one for now)"),
    "seed": Param(int, 0, bounds=NON_NEGATIVE, doc="random seed of the packing"),
    "arch": Param(str, "auto", choices=("cpu", "gpu", "auto"), doc="compute backend"),
    "contact": Param(str, None, choices=("linear", "rolling"),
                     doc="contact law; unset = the material's"),
    "material": None,    # below: optional (material_file instead)
    "material_file": Param(str, None, doc="material file written by tidem calibrate (instead of material)"),
    "fill": FILL,
    "criteria": CRITERIA,
    "judge": JUDGE,
    "output": OUTPUT,
    "smoke": Any(default={}, doc="overrides (dotted keys allowed) applied by --smoke for a "
                                 "reduced-size run"),
}


class _OptionalSection(Section):
    """A section that resolves to None when absent or null."""

    def validate(self, value, path: str, ctx: Context, leading_keys=()):
        if value is None:
            return None
        return super().validate(value, path, ctx, leading_keys)

    @property
    def default(self):
        return None

    def default_value(self, ctx: Context, path: str = ""):
        return None


_COMMON["material"] = _OptionalSection(
    {**MATERIAL.fields, "name": Param(str, "fill", doc="material name")}, rules=MATERIAL.rules,
    doc="the fill's material: the engine's material keys (or material_file)")

SLOPE_CASE_SCHEMA = Section({
    **_COMMON,
    "slope": SLOPE,
    "strength_reduction": STRENGTH,
}, rules=[_one_material], doc="a slope: fill, carve, release, cycle, judge")

DYKE = Section({
    "length": Param(float, bounds=POSITIVE, unit="m", doc="base length of the embankment"),
    "height": Param(float, bounds=POSITIVE, unit="m", doc="embankment height"),
    "angle": Param(float, bounds=(Open(0), Open(90)), unit="deg", doc="angle of both faces"),
}, doc="the trapezoidal embankment carved out of the fill (from x = 0)")

SIGNAL = Section({
    "type": Param(str, "harmonic", choices=("harmonic", "record"), doc="built-in sine or a CSV record"),
    "pga_g": Param(float, 0.2, bounds=POSITIVE, doc="harmonic: peak base acceleration [g]"),
    "cycles": Param(float, 5.0, bounds=POSITIVE, doc="harmonic: number of cycles"),
    "taper_cycles": Param(float, 0.0, bounds=NON_NEGATIVE,
                          doc="harmonic: sin^2 ramps of this many cycles at both ends"),
    "path": Param(str, None, doc="record: CSV of (time, acceleration) or one column with time_step"),
    "units": Param(str, "g", choices=("g", "m/s2"), doc="record: acceleration units"),
    "time_step": Param(float, None, bounds=POSITIVE, unit="s", doc="record: sample interval"),
    "taper": Param(float, 0.0, bounds=NON_NEGATIVE, unit="s", doc="record: taper at both ends"),
    "baseline_correction": Param(bool, True, doc="record: make the base end at rest where it started"),
}, doc="the base acceleration (tidem.seismic.signals)")


def _record_needs_path(values: dict, path: str, ctx: Context) -> None:
    if values["type"] == "record" and values["path"] is None:
        raise CaseError(f"{path}.path", "required with type: record")


SIGNAL.rules = (_record_needs_path,)

SHAKING = Section({
    "signal": SIGNAL,
    "frequencies": ListOf(Param(float, bounds=POSITIVE), default=[3.0, 1.0, 0.3], min_items=1,
                          unit="Hz", doc="one run per frequency (harmonic signal), each from the "
                                         "same settled dyke"),
    "damping": Param(float, 0.05, bounds=(0, Open(1)), doc="local damping while shaking"),
    "chunk_steps": Param(int, None, bounds=(1, None),
                         doc="steps of constant base velocity; unset = 1/100 of a period"),
    "after_steps": Param(int, 0, bounds=(0, None), doc="steps after the signal, base at rest"),
    "checkpoint_every": Param(int, 20_000, bounds=(0, None),
                              doc="steps between the checkpoints of a shaking (0: none; the "
                                  "settled dyke and each finished frequency are saved anyway)"),
    "layers": Param(int, 8, bounds=(1, None), doc="layers of the maximum-acceleration profile"),
    "a_yield_g": Param(float, "measured", bounds=POSITIVE, keywords=("measured",),
                       doc="yield acceleration of the Newmark estimate [g]; measured = by tilting "
                           "gravity (pseudo-static) until the criteria declare failure"),
    "yield_step": Param(float, 0.05, bounds=POSITIVE, doc="step of the pseudo-static coefficient"),
    "yield_trial_steps": Param(int, 10_000, bounds=(1, None), doc="steps of each pseudo-static trial"),
}, doc="the base excitation (tidem.seismic.shaking)")

DYKE_CASE_SCHEMA = Section({
    **_COMMON,
    "dyke": DYKE,
    "shaking": SHAKING,
}, rules=[_one_material], doc="a dyke on a driven base row: fill, carve, release, judge, shake")
