"""One design point: a lab test run for one set of micro-parameters.

A :class:`LabSimulator` holds a resolved lab case (:mod:`tidem.io.lab_schema`)
and the names of the parameters being calibrated.  Called with a mapping of
parameter values it writes them into a copy of the case, checks the copy
against the lab schema, makes the sample and runs the compression test at each
confining pressure of the case (:mod:`tidem.lab.cases`), and returns the
shearing curves as plain lists.  It holds no Taichi object, so it pickles: every
design point runs in a worker process of an executor (:mod:`.executors`), which
initialises Taichi once and builds one World per point (kernels come from the
offline cache after the first).

Parameter names
---------------
``kn``, ``ks`` and ``friction`` (alias ``mu``), ``rolling_friction``,
``rolling_stiffness``, ``modulus`` (E*, with ``stiffness: modulus``) are keys of
the particles' material; ``ks_kn`` is the ratio ks / kn (ks follows kn when
the ratio is not calibrated, so kn alone keeps the case's ratio).  Any other name
is a key path of the case (``materials[0].friction``, ``specimen.porosity``), so
keys the lab cases gain (bond strengths, Weibull sigma0) can be calibrated as
they appear.

Replicates
----------
A sample of a few hundred grains answers a change of its parameters with a
change of its curves that is partly chaotic (docs/calibration.md, "On the
DEM"): a different packing would answer differently.  With ``replicates = K``
a parameter set is simulated on K packings, the case's seed and the K - 1 next
ones (``seed`` is the lab case's packing seed, a key like any other), and the
result is the mean of their curves; the scatter of the mean falls as 1/sqrt(K)
while the data, made the same way at the truth, still give J = 0 there.  Each
replicate is its own point (:meth:`LabSimulator.replicate_points`), so an
executor runs them in parallel (:meth:`LabSimulator.simulate`, one packing) and
the cache stores each one; :meth:`LabSimulator.combine` makes their mean.

One specimen (``preparation = "fixed"``)
----------------------------------------
By default every point consolidates the densified sample anew with its own
materials (``"each_point"``).  That consolidation is a dynamic rearrangement of
a frictionless packing, and it is where the chaos starts: a change of kn by
1e-3, which changes an overlap by about 4e-6 radii, moves the consolidated grains
by 0.02-0.04 radii (RMS), so each point shears a packing of its own
(docs/calibration.md, "One specimen").  With ``"fixed"``
the sample is consolidated once per pressure with the lab case's own materials
(the reference), as a laboratory calibrates on one specimen, and each point
restores that consolidated state, sets its materials in small steps under the
servo (the overlaps, hence the stresses, follow the stiffness: a jump of 40 %
would shake the packing) and holds the confining stress again
(:func:`reequilibrate`) before shearing.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["LabSimulator", "MATERIAL_KEYS", "ALIASES", "SEED", "PREPARATIONS", "apply_parameters", "case_key",
           "mean_result", "reequilibrate"]

MATERIAL_KEYS = ("kn", "ks", "friction", "rolling_friction", "rolling_stiffness", "modulus")
ALIASES = {"mu": "friction", "E": "modulus", "E_star": "modulus"}
RATIO = "ks_kn"
SEED = "seed"            # the lab case's packing seed: what tells replicates apart
PREPARATIONS = ("each_point", "fixed")
# "fixed": materials change towards a point's in steps of at most this ratio of kn (or ks)
RAMP_RATIO = 1.1


def _material_index(case: dict) -> int:
    name = case["specimen"]["material"]
    return next(i for i, m in enumerate(case["materials"]) if m["name"] == name)


def apply_parameters(case: dict, values: dict) -> dict:
    """A copy of the resolved lab ``case`` with the parameter ``values`` written in
    (validated again: a value out of the schema's bounds is a CaseError)."""
    from ..io import load_case
    from ..io.schema import set_by_path

    out = copy.deepcopy(case)
    out.pop("smoke", None)
    k = _material_index(out)
    material = out["materials"][k]
    ratio = None
    if material.get("kn") and material.get("ks"):
        ratio = material["ks"] / material["kn"]
    for name, value in values.items():
        key = ALIASES.get(name, name)
        if key == RATIO:
            continue
        if key in MATERIAL_KEYS:
            material[key] = float(value)
        elif key == SEED:
            out[SEED] = int(value)
        else:
            set_by_path(out, key, float(value), origin="calibration parameter")
    if RATIO in values:
        material["ks"] = float(values[RATIO]) * material["kn"]
    elif "kn" in values and "ks" not in values and ratio is not None:
        material["ks"] = ratio * material["kn"]
    return load_case(out)


def case_key(case: dict) -> str:
    """A short hash of everything in a resolved case that can change a result."""
    relevant = {k: v for k, v in case.items() if k not in ("output", "smoke", "name")}
    text = json.dumps(relevant, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class LabSimulator:
    """Runs the lab ``case`` (a resolved compression case: biaxial, triaxial,
    triaxial_cube) for a parameter set; ``pressures`` limits the confining
    pressures run (default: the case's ``test.sigma3``); ``replicates`` is the
    number of packings whose mean curves a parameter set gives (see above).

    >>> sim = LabSimulator(case)
    >>> result = sim({"kn": 5e7, "ks_kn": 0.5, "mu": 0.5})
    >>> result["curves"][0]["sigma3"], result["curves"][0]["q"][-1]
    """

    case: dict
    pressures: tuple | None = None
    arch: str | None = "cpu"
    calls: int = field(default=0, compare=False)
    replicates: int = 1
    preparation: str = "each_point"

    def __post_init__(self):
        from ..lab.cases import COMPRESSION

        kind = self.case["test"]["type"]
        if kind not in COMPRESSION:
            raise ValueError(f"calibration simulator: test.type {kind!r} is not a compression test "
                             f"({', '.join(COMPRESSION)})")
        if self.pressures is not None:
            self.pressures = tuple(float(p) for p in self.pressures)
        if int(self.replicates) < 1:
            raise ValueError(f"calibration simulator: replicates must be >= 1, got {self.replicates}")
        self.replicates = int(self.replicates)
        if self.preparation not in PREPARATIONS:
            raise ValueError(f"calibration simulator: preparation must be one of {', '.join(PREPARATIONS)}, "
                             f"got {self.preparation!r}")

    def key(self) -> str:
        """Identifies the simulation apart from the parameters (for the cache)."""
        case = copy.deepcopy(self.case)
        if self.pressures is not None:
            case["test"]["sigma3"] = list(self.pressures)
        case["arch"] = self.arch or case["arch"]
        if self.preparation != "each_point":     # the default keeps the keys caches were made with
            case["calibration_preparation"] = self.preparation
        return case_key(case)

    def replicate_points(self, values: dict) -> list[dict]:
        """The simulations a parameter set stands for: ``values`` itself (the case's
        seed; with one replicate, the only one) and ``values`` with each of the next
        ``replicates - 1`` packing seeds."""
        base = int(self.case[SEED])
        return [dict(values)] + [dict(values, **{SEED: base + i}) for i in range(1, self.replicates)]

    def combine(self, results: list) -> dict:
        """The result of a parameter set from its replicates' results (their order)."""
        return mean_result(results)

    def __call__(self, values: dict) -> dict:
        """The result of a parameter set: the mean over the replicates' packings."""
        return self.combine([self.simulate(p) for p in self.replicate_points(values)])

    def simulate(self, values: dict) -> dict:
        """One packing's result (a replicate point of :meth:`replicate_points`)."""
        self.calls += 1
        case = apply_parameters(self.case, values)
        reference = _preparation_case(self.case, values)
        if self.pressures is not None:
            case["test"]["sigma3"] = list(self.pressures)
        return run_compression_curves(case, reference, arch=self.arch, preparation=self.preparation)


def mean_result(results: list) -> dict:
    """The mean curves of several results of the same test (replicates): each
    pressure's q, eps_v and measured sigma3 (where given) averaged at the axial
    strains of the first result below the smallest last strain of any, and at
    that strain (linear interpolation).  One result is returned as it is."""
    if len(results) == 1:
        return results[0]
    curves = []
    for parts in zip(*(r["curves"] for r in results)):
        first = parts[0]
        end = min(max(c["eps1"]) for c in parts)
        eps = np.asarray(first["eps1"], float)
        eps = np.append(eps[eps < end], end)     # to the end every replicate reaches, not a row short
        mean = {"sigma3": float(first["sigma3"]), "eps1": eps.tolist()}
        for key in [k for k in ("q", "eps_v", "sigma3_measured") if k in first]:
            rows = []
            for c in parts:
                x = np.asarray(c["eps1"], float)
                order = np.argsort(x, kind="stable")
                rows.append(np.interp(eps, x[order], np.asarray(c[key], float)[order]))
            mean[key] = np.mean(rows, axis=0).tolist()
        curves.append(mean)
    return {"curves": curves, "n_particles": int(results[0]["n_particles"]),
            "n_particles_each": [int(r["n_particles"]) for r in results],
            "seconds": round(sum(float(r["seconds"]) for r in results), 3)}


# the prepared samples of a worker process: preparation key -> (sample, saved state,
# porosity), the most recent last; a few are held, so that replicates on other
# packings, run by the same worker in turn, do not densify their samples again
_PREPARED: dict = {}
_HELD = 8


def _preparation_case(case: dict, values: dict) -> dict:
    """The case the sample is made from: the reference case with only the
    parameters that are not material properties applied (those change the packing)."""
    geometric = {k: v for k, v in values.items()
                 if ALIASES.get(k, k) not in MATERIAL_KEYS + (RATIO,) and not _is_material_path(k)}
    return apply_parameters(case, geometric) if geometric else case


def _is_material_path(name: str) -> bool:
    return name.startswith("materials[")


def prepared_sample(case: dict, arch: str | None = None):
    """The densified sample of ``case`` for this process: made (and its World
    compiled) once, then reused by every point with the same preparation.
    Returns the sample, its saved densified state, the porosity reached and the
    consolidated states of ``"fixed"`` preparation (pressure -> saved state)."""
    from ..lab import cases as LC

    key = (case_key(case), arch)
    held = _PREPARED.pop(key, None)
    if held is None:
        while len(_PREPARED) >= _HELD:
            oldest = next(iter(_PREPARED))
            _PREPARED.pop(oldest)[0].world.destroy()
        sample, porosity = LC.build_sample(case, arch)
        densified = LC.densify(case, sample, porosity)
        held = (sample, sample.save(), densified, {})
    _PREPARED[key] = held                 # most recently used last
    return held


def _material_props(case: dict, sample) -> dict:
    """name -> the engine's keyword arguments of each material of ``case``, the
    default walls' included (they take the particles' stiffness,
    tidem.generate.prep; the membrane is set apart, as its fraction of the platens')."""
    from ..lab import cases as LC

    w = sample.world
    out = {}
    for m in case["materials"]:
        props = LC._material_kwargs(case, m["name"])
        out[props.pop("name")] = props
    particle = LC._material_kwargs(case, case["specimen"]["material"])
    if case["specimen"]["wall_material"] is None:
        wall = w.wall_specs[sample.specimen.axial_walls[0]]["material"]
        name = w.materials[wall]["name"]
        if particle.get("stiffness") == "modulus":
            out[name] = {"modulus": particle["modulus"], "stiffness_ratio": particle.get("stiffness_ratio", 1.0)}
        else:
            out[name] = {"kn": particle["kn"], "ks": particle["kn"]}
    return out


def _set_materials(case: dict, sample, props: dict | None = None) -> None:
    """Write the point's materials into the reused World, as a fresh build would
    have made them (``props``: :func:`_material_props` of ``case``, or a blend of
    two such on the way from one to the other)."""
    from ..lab import cases as LC

    w = sample.world
    for name, values in (props or _material_props(case, sample)).items():
        w.set_material(name, **values)
    sample.friction = LC._material_kwargs(case, case["specimen"]["material"])["friction"]  # restored after a recipe
    if case["test"].get("membrane") is not None:
        from ..lab.triaxial import use_membrane

        use_membrane(sample, case["test"]["membrane"])


def _blend(a: dict, b: dict, t: float) -> dict:
    """Materials a fraction ``t`` of the way from ``a`` to ``b``: geometric for
    positive numbers (stiffnesses change by the same ratio each step), linear otherwise
    (at t = 1, ``b`` to round-off: the built-in curves were made so)."""
    out = {}
    for name, props in b.items():
        out[name] = {}
        for key, value in props.items():
            start = a.get(name, {}).get(key, value)
            if isinstance(value, (int, float)) and not isinstance(value, bool) and isinstance(start, (int, float)):
                if value > 0 and start > 0:
                    value = start * (value / start) ** t
                else:
                    value = start + (value - start) * t
            out[name][key] = value
    return out


def _ramp_stages(a: dict, b: dict) -> int:
    """Steps of at most RAMP_RATIO in any stiffness from materials ``a`` to ``b``."""
    worst = 1.0
    for name, props in b.items():
        for key in ("kn", "ks", "modulus"):
            x, y = a.get(name, {}).get(key), props.get(key)
            if isinstance(x, (int, float)) and isinstance(y, (int, float)) and x > 0 and y > 0:
                worst = max(worst, y / x, x / y)
    return max(1, math.ceil(math.log(worst) / math.log(RAMP_RATIO) - 1e-9))


def consolidated_state(reference: dict, held, run) -> dict:
    """The sample of ``held`` (:func:`prepared_sample`) consolidated to ``run``'s
    stress with the reference case's materials, made once per process."""
    from ..lab import cases as LC

    sample, saved, densified, consolidated = held
    stress = float(run.stress)
    if stress not in consolidated:
        sample.restore(saved)
        _set_materials(reference, sample)
        LC.consolidate(reference, sample, stress, densified)
        consolidated[stress] = sample.save()
    return consolidated[stress]


def reequilibrate(reference: dict, case: dict, sample, stress: float) -> int:
    """From the reference's consolidated specimen to the point's materials: the
    stiffnesses change in steps of at most RAMP_RATIO, each held under the servo
    at ``stress`` until the walls are back within tolerance, then the last held
    as consolidation holds it (tidem.generate.prep.consolidate).  Returns the
    steps run.  The packing is the reference's: only the overlaps and the
    stored contact forces follow the materials, so nearby parameters shear
    nearby specimens."""
    from ..generate import prep

    sp = case["specimen"]
    a, b = _material_props(reference, sample), _material_props(case, sample)
    n = _ramp_stages(a, b)
    start = sample.world.step_count
    for k in range(1, n + 1):
        _set_materials(case, sample, _blend(a, b, k / n))
        prep.consolidate(sample, stress, tol=sp["tol"], max_steps=sp["max_steps"],
                         hold_checks=1 if k < n else 5)
    return sample.world.step_count - start


def run_compression_curves(case: dict, reference: dict | None = None, arch: str | None = None,
                           crushable: bool = False, preparation: str = "each_point") -> dict:
    """The shearing curves (eps1, q, eps_v; compression positive, from the start
    of shearing) of a resolved compression case, one per confining pressure.
    ``crushable``: the case's ``breakage:`` section acts while shearing (the lab
    runner's order: consolidated unbreakable, then the breakage attached for the
    test), and each curve also gives its number of breakages.

    The sample is the one ``reference`` makes (default: ``case``), densified with
    the reference's material; the case's own materials are set before each
    pressure's consolidation.  Every point starts from the same saved state, so
    its result does not depend on what the process ran before.  ``preparation``
    ``"fixed"``: every point starts from the reference's consolidated specimen
    and re-equilibrates it with its own materials (:func:`reequilibrate`)."""
    from ..lab import cases as LC

    t0 = time.perf_counter()
    reference = reference or case
    held = prepared_sample(reference, arch)
    sample, saved, densified, _ = held
    curves = []
    for run in LC.plan_runs(case):
        if preparation == "fixed":
            sample.restore(consolidated_state(reference, held, run))
            reequilibrate(reference, case, sample, run.stress)
        else:
            sample.restore(saved)
            _set_materials(case, sample)
            LC.consolidate(case, sample, run.stress, densified)
        test = LC.make_test(case, sample, run)
        test.snapshots = False
        crushing = LC.start_breakage(case, sample) if crushable else None
        try:
            test.run(None)
        finally:
            if crushing is not None:
                crushing[0].detach()
        rows = LC._shear_rows(test)        # the lab runner's own cut of the shearing rows
        curve = {"sigma3": float(run.pressure),
                 **{key: np.asarray(rows[key], float).tolist() for key in ("eps1", "q", "eps_v")},
                 "sigma3_measured": np.asarray(rows["sigma3"], float).tolist()}
        if crushing is not None:
            curve["breakages"] = len(crushing[0].events)
        curves.append(curve)
    return {"curves": curves, "n_particles": int(sample.world.n),
            "seconds": round(time.perf_counter() - t0, 3)}
