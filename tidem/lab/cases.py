"""Lab tests from case files: build the sample, run the test, write the outputs.

:func:`run_lab_case` takes a resolved lab case (:data:`tidem.io.lab_schema.LAB_CASE_SCHEMA`,
a case with a ``test:`` section) and writes, in the output folder:

* ``case.resolved.yaml``: the case as run (defaults, ``--smoke`` and ``--set`` applied);
* one folder per run (a confining pressure; the oedometer and the cyclic test
  have one run): ``history.csv``, ``snapshots/*.png`` and the test's own
  ``summary.json`` (:class:`tidem.lab.protocol.LabTest`);
* the plots (:mod:`tidem.io.plots`): compression tests ``q_eps1.png`` (q and eps_v
  against eps1, every pressure together), ``stress_ratio.png`` (q/p) and
  ``mohr.png`` (the peak states' Mohr circles with the Mohr-Coulomb envelope, seed
  001 eq. 3); the oedometer ``e_log_sigma.png``; the cyclic test ``hysteresis.png``
  and ``plastic_strain.png`` (with the seed 003 eq. 8 fit);
* ``summary.json``: the preparation, each run's summary, a table of the results
  (peak q, friction and dilatancy angles, E50, Es, E_ur, servo deviation ...),
  the envelope and the timings.

The sample is made once (:mod:`tidem.generate.prep`: placed, densified with the
recipe's friction) and saved; every run restores it, consolidates it to its own
pressure and runs its test on the same World (one compilation for all runs).
"""

from __future__ import annotations

import inspect
import json
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .. import __version__
from .. import io as tio
from ..io import CaseError
from ..io.schema import show
from . import measures as M

__all__ = ["run_lab_case", "write_resolved", "write_summary", "build_sample", "make_test", "plan_runs", "RENAMES", "RUNNER_KEYS",
           "TEST_CLASSES", "COMPRESSION", "class_options", "rate_for_inertial_number"]

# bond strength [Pa] of clusters while the sample is prepared
UNBREAKABLE = 1.0e30
# test type -> (module of tidem.lab, class)
TEST_CLASSES = {"biaxial": ("biaxial", "Biaxial"), "triaxial": ("triaxial", "Triaxial"),
                "triaxial_cube": ("triaxial", "Triaxial"), "oedometer": ("oedometer", "Oedometer"),
                "cyclic_triaxial": ("cyclic", "Cyclic")}
COMPRESSION = ("biaxial", "triaxial", "triaxial_cube")

# case keys of ``test`` whose class argument has a longer name
RENAMES = {"membrane": "membrane_stiffness", "S_L": "stress_level", "U_a": "amplitude"}
# keys of ``test`` the runner turns into arguments itself; every other key is passed on as it is
RUNNER_KEYS = ("type", "sigma3", "pressure", "strain_rate", "inertial_number",
               "reference_max_strain", "reference_post_peak_strain")

# the numbers of each run that summary.json lists side by side
RESULT_KEYS = {
    "compression": ("q_peak", "eps1_at_q_peak", "sigma1_at_q_peak", "sigma3_at_q_peak",
                    "peak_stress_ratio", "phi_peak_deg", "phi_residual_deg", "psi_deg", "E50",
                    "sigma3_deviation_mean", "sigma3_deviation_max", "love_weber_error_max",
                    "plastic_strain", "E_ur", "B_m", "B_g", "B_r", "breakages"),
    "oedometer": ("Es", "Es_unload", "Es_reload", "es_range", "Cc", "Cs", "K0", "all_settled"),
    "cyclic_triaxial": ("q_peak", "q_min", "q_max", "cycles_completed", "E_ur", "eq8", "failed"),
}


@dataclass
class Run:
    """One test of a case: its folder name, confining pressure (None: oedometer)
    and the isotropic stress the sample is consolidated to before it."""

    label: str
    pressure: float | None
    stress: float


# ---------------------------------------------------------------------- planning
def _kpa(value: float) -> str:
    return f"{value / 1e3:g}"


def plan_runs(case: dict) -> list[Run]:
    """The runs of a case: one per confining pressure of a compression test."""
    t, stress = case["test"], case["specimen"]["stress"]
    if t["type"] in COMPRESSION:
        return [Run(f"sigma3_{_kpa(s)}kPa", s, stress or s) for s in t["sigma3"]]
    if t["type"] == "oedometer":
        return [Run("oedometer", None, stress or t["stages"][0])]
    return [Run(f"P_{_kpa(t['pressure'])}kPa", t["pressure"], stress or t["pressure"])]


# ---------------------------------------------------------------------- the sample
def _material_kwargs(case: dict, name: str) -> dict:
    """``World.add_material`` keywords of the case material ``name`` (tidem.io.material_kwargs)."""
    return tio.material_kwargs(next(m for m in case["materials"] if m["name"] == name))


def _porosity(case: dict, psd) -> float:
    """The target porosity: given, or the one ``count`` particles give in the specimen."""
    sp = case["specimen"]
    if sp["porosity"] is not None:
        return sp["porosity"]
    n = 1.0 - sp["count"] * psd.mean_volume(case["dim"]) / _specimen_volume(case)
    if not 0.05 < n < 0.95:
        raise CaseError("specimen.count", f"{sp['count']} particles give a porosity of {n:.3g} in "
                                          "this specimen; choose a count for a porosity in (0.05, 0.95)")
    return n


def _specimen_volume(case: dict) -> float:
    size = case["specimen"]["size"]
    if case["specimen"]["shape"] == "cylinder":
        return math.pi * (0.5 * size[0]) ** 2 * size[1]
    return float(np.prod(size))


def _psd(case: dict):
    from ..generate import psd_from_spec

    try:
        psd = psd_from_spec(case["specimen"]["psd"])
    except ValueError as exc:
        raise CaseError("specimen.psd", str(exc)) from None
    size = case["specimen"]["size"]
    dmax = psd.d_range[1]
    if min(size) < 3.0 * dmax:
        raise CaseError("specimen.size", f"{show(size)} holds fewer than 3 of the largest "
                                         f"particles ({dmax:g} m) across")
    return psd


def _template(case: dict):
    """The clump template of ``specimen.grains`` (tidem.generate.clumps)."""
    from ..generate.clumps import template_from_spec

    try:
        return template_from_spec(case["specimen"]["grains"], case["dim"])
    except ValueError as exc:
        raise CaseError("specimen.grains", str(exc)) from None


def build_sample(case: dict, arch: str | None = None):
    """The placed (not yet densified) sample of a case: a
    :class:`tidem.generate.prep.Sample`, and the porosity it is to be densified to."""
    from ..generate import InsertionError, prep

    sp, dim = case["specimen"], case["dim"]
    psd = _psd(case)
    porosity = _porosity(case, psd)
    material = _material_kwargs(case, sp["material"])
    wall = None
    if sp["wall_material"] is not None:
        wall = _material_kwargs(case, sp["wall_material"])
    options = {"local_damping": case["engine"]["local_damping"],
               "dt_safety": case["engine"]["dt_safety"], "arch": arch or case["arch"],
               "wall_material": wall, "contact": case["materials"][0]["contact"]}
    rng = np.random.default_rng(case["seed"])
    try:
        if sp["grains"] is not None and sp["grains"]["type"] == "cluster":
            from ..breakage import clusters as C

            g = sp["grains"]
            law = C.bond_law_from_spec(g["bond"], g)
            # made, densified and consolidated uncrushable: the bonds get their strength
            # when each test starts (watch_clusters), as fragment replacement starts then
            sample = C.random_box_cluster_sample(
                C.templates_from_spec(g, dim, rng), law.with_(tensile_strength=UNBREAKABLE), psd,
                np.zeros(dim), np.asarray(sp["size"], float), porosity, rng, material, **options)
            sample.cluster_law = law
        elif sp["grains"] is not None:
            sample = prep.random_box_clump_sample(_template(case), psd, np.zeros(dim),
                                                  np.asarray(sp["size"], float), porosity, rng,
                                                  material, **options)
        elif sp["shape"] == "box":
            sample = prep.random_box_sample(psd, np.zeros(dim), np.asarray(sp["size"], float),
                                            porosity, rng, material, method=sp["method"], **options)
        else:
            diameter, height = sp["size"]
            sample = prep.random_cylinder_sample(psd, (0.0, 0.0, 0.0), 0.5 * diameter, height,
                                                 porosity, rng, material, method=sp["method"],
                                                 **options)
    except InsertionError as exc:
        raise CaseError("specimen", str(exc)) from None
    if case["test"].get("membrane") is not None:
        from .triaxial import use_membrane

        # the membrane from the start (seed 003), on the lateral walls of any specimen (the
        # biaxial test's side lines too): its material exists before the first run (no
        # second compilation), and consolidation already holds the soft wall
        use_membrane(sample, case["test"]["membrane"])
    b = case.get("breakage") or {}
    if b.get("model", "none") == "frm":
        # room for the fragments before the first run, as FragmentReplacement.attach
        # reserves it: grown when the test starts, the containers compile every kernel again
        from ..breakage.frm import reserved_capacity

        sample.world.reserve(reserved_capacity(sample.world.n, b["reserve"]))
    return sample, porosity


def densify(case: dict, sample, porosity: float) -> float:
    """Densify to ``porosity`` with the recipe's friction; returns the porosity reached."""
    from ..generate import prep

    sp = case["specimen"]
    with prep.recipe_friction(sample.world, sample.material, sp["recipe"], restore=sample.friction):
        if getattr(sample, "clusters", None) is not None:   # bonded clusters move whole
            from ..breakage.clusters import contract_clusters

            reached = contract_clusters(sample, sample.clusters, porosity, relax_steps=sp["relax_steps"])
        else:
            reached = prep.densify(sample, porosity, method=sp["method"], relax_steps=sp["relax_steps"])
    sample.growth = 1.0     # nothing is left to grow: the preparation of each run only consolidates
    return reached


def consolidate(case: dict, sample, stress: float, densified: float) -> dict:
    """Isotropic consolidation of the densified sample to ``stress`` (recipe
    friction, then the material's: tidem.generate.prep.prepare); returns its report."""
    from ..generate import prep

    sp = case["specimen"]
    # no growth is pending, so prepare() only consolidates
    report = prep.prepare(sample, stress, method="expansion", recipe=sp["recipe"], tol=sp["tol"],
                          relax_steps=sp["relax_steps"], max_steps=sp["max_steps"])
    report.update(method=sp["method"], densified_porosity=densified)
    return report


# ---------------------------------------------------------------------- the test
def _test_class(kind: str):
    from importlib import import_module

    module, name = TEST_CLASSES[kind]
    try:
        return getattr(import_module(f"tidem.lab.{module}"), name)
    except (ImportError, AttributeError):
        raise CaseError("test.type", f"the {kind} test is not available in this version") from None


def rate_for_inertial_number(world, pressure: float, inertial: float, d_mean=None) -> float:
    """The strain rate whose inertial number at ``pressure`` is ``inertial``
    (seed 003 §2.3: I = rate d sqrt(rho / p), d the mean diameter; ``d_mean`` given:
    that of the grains, e.g. bonded clusters)."""
    d_grains, density = M.grain_scales(world)     # clumps: equivalent diameters, their volumes
    d_mean = d_grains if d_mean is None else d_mean
    return inertial / M.inertial_number(1.0, d_mean, density, pressure)


def class_options(case: dict) -> dict:
    """The keys of ``test`` the runner passes on, under the classes' argument names."""
    return {RENAMES.get(k, k): v for k, v in case["test"].items() if k not in RUNNER_KEYS}


def make_test(case: dict, sample, run: Run):
    """The test object of one run on a consolidated sample."""
    t, out = case["test"], case["output"]
    kind = t["type"]
    cls = _test_class(kind)
    options = class_options(case)
    options.update(history_every=out["history_every"], snapshot_every=out["snapshot_every"] or None,
                   snapshot_field=out["snapshot_field"])
    if "plot" in inspect.signature(cls).parameters:
        options["plot"] = False          # the runner draws every run's curves together
    if kind == "biaxial":
        # the Biaxial class has no membrane argument: build_sample put the membrane on
        options.pop("membrane_stiffness", None)
    if kind != "oedometer":
        rate = t["strain_rate"]
        if rate == "auto":
            cs = getattr(sample, "clusters", None)    # a cluster is one grain
            rate = rate_for_inertial_number(sample.world, run.pressure, t["inertial_number"],
                                            None if cs is None else float(np.mean(cs.sizes)))
    try:
        if kind in COMPRESSION:
            test = cls(sample, sigma3=run.pressure, strain_rate=rate, **options)
        elif kind == "oedometer":
            test = cls(sample, **options)
        else:
            test = cls(sample, pressure=run.pressure, reference_strain_rate=rate,
                       reference={"max_strain": t["reference_max_strain"],
                                  "post_peak_strain": t["reference_post_peak_strain"]}, **options)
    except ValueError as exc:       # a combination of keys the schema cannot see
        raise CaseError("test", str(exc)) from None
    test.snapshots = out["snapshots"]
    return test


# ---------------------------------------------------------------------- breakage
def fragment_replacement(world, breakage: dict, material: str, seed: int, stress=None):
    """The fragment replacement (not attached) of a resolved ``breakage:`` section for
    the particles of ``material`` (``stress``: the particle-stress kernels of an earlier
    one of the same World to reuse); a bad value is a one-line case error."""
    from ..breakage import FragmentReplacement, WeibullStrength

    b = breakage
    try:
        return FragmentReplacement(
            world, WeibullStrength(m=b["m"], sigma0=b["sigma0"], d0=b["d0"], n_d=b["n_d"]),
            d_min=b["d_min"], check_every=b["check_every"], expand_stages=b["expand_stages"],
            expand_interval=b["expand_interval"], relax_steps=b["relax_steps"],
            clamp_speed=b["clamp_speed"], materials=[material], seed=seed,
            reserve=b["reserve"], growth=b["growth"], growth_overlap=b["growth_overlap"], stress=stress)
    except ValueError as exc:
        raise CaseError("breakage", str(exc)) from None


def start_breakage(case: dict, sample):
    """Crushable particles for one run (``breakage.model: frm``): the fragment
    replacement of the sample's World attached (kept on the sample and reset, so
    every run reuses its kernels), with the gradation it starts from; None when
    the particles do not break.  A run whose ``breakage:`` section or seed differs
    from the one the kept replacement was made for (a calibration or gap point at
    another Weibull strength, on the same prepared sample) gets a replacement of its
    own, on the same kernels."""
    import json

    b = case.get("breakage") or {}
    if b.get("model", "none") != "frm":
        return None
    settings = json.dumps([b, case["seed"], sample.material], sort_keys=True, default=str)
    frm = getattr(sample, "fragment_replacement", None)
    if frm is None or getattr(sample, "fragment_settings", None) != settings:
        if frm is not None:
            frm.detach()
        frm = fragment_replacement(sample.world, b, sample.material, case["seed"],
                                   stress=None if frm is None else frm.stress)
        sample.fragment_replacement, sample.fragment_settings = frm, settings
    frm.reset()
    frm.attach()
    w = sample.world
    return frm, frm.equivalent_radii()[w.active], w.masses[w.active]


def watch_clusters(sample, test):
    """Bonded clusters (``specimen.grains: {type: cluster}``): their breakage
    bookkeeping from the start of the test (tidem.breakage.clusters.ClusterWatch),
    its columns in the test's history and its state in the snapshots, the bonds given
    their strength; None without."""
    cs = getattr(sample, "clusters", None)
    if cs is None:
        return None
    from ..breakage.clusters import ClusterWatch, set_strength

    set_strength(sample.world, cs, sample.cluster_law)
    watch = ClusterWatch(sample.world, cs)
    test.extra_measures.append(watch.measure)
    sample.world.clusters = watch
    return watch


def breakage_summary(frm, radii0, masses0) -> dict:
    """Breakage of one run: events, particles, B_m, B_g, B_r, B_r* and the size
    distributions by mass before and after (``psd``: sieves, before, after)."""
    from ..breakage import psd_by_mass, sieve_sizes

    w = frm.world
    sieves = sieve_sizes(radii0, d_min=0.2 * float(np.min(radii0)))
    now = frm.equivalent_radii()[w.active]
    psd = {"sieves": sieves, "before": psd_by_mass(radii0, sieves, masses0, w.dim),
           "after": psd_by_mass(now, sieves, w.masses[w.active], w.dim)}
    # the particles and mass the run started from, and the mass now (replacement keeps it)
    kept = {"particles_before": len(radii0), "mass_before": float(np.sum(masses0)),
            "mass_after": float(np.sum(w.masses[w.active]))}
    return {**frm.summary(), **frm.indices(radii0, masses0), **kept, "psd": psd}


# ---------------------------------------------------------------------- results
STRAINS = ("eps1", "eps1_mid", "eps3", "eps3_mid", "eps_v")


def _shear_rows(test) -> dict:
    """History arrays from the start of shearing on (unloading and reloading included).

    A test that records its first shearing row only after ``history_every`` steps
    (the biaxial test) starts here from the row that ended the phase before, taken
    at the step shearing began: its state is the origin of the strains, so they are
    zero there and its stresses are the curves' first point."""
    h = test.history()
    index = test.state.get("shear_phase")
    if index is None or not h:
        return {}
    on = h["phase"] >= index
    start = next((p["start_step"] for p in test.phase_log if p["name"] == "shear"), None)
    first = int(np.argmax(on)) if on.any() else None
    if first and start is not None and h["step"][first] != start and h["step"][first - 1] == start:
        on[first - 1] = True
    out = {key: values[on].astype(float) if key in STRAINS else values[on] for key, values in h.items()}
    if len(out["step"]) and out["step"][0] == start and out["phase"][0] < index:
        for key in STRAINS:
            if key in out:
                out[key][0] = 0.0
    return out


def _peak_and_fits(test, dim: int) -> dict:
    """Peak q, strength, dilatancy and E50 of a compression curve (tidem.calibrate.fits),
    for a test whose summary does not give them (the biaxial test)."""
    from ..calibrate import fits

    c = _shear_rows(test)
    if len(c.get("eps1", ())) < 3:
        return {}
    e1, q, ev = c["eps1"], c["q"], c["eps_v"]
    k = int(np.argmax(q))
    out = {"q_peak": float(q[k]), "eps1_at_q_peak": float(e1[k]),
           "sigma1_at_q_peak": float(c["sigma1"][k]), "sigma3_at_q_peak": float(c["sigma3"][k])}
    for key, call in (("phi", lambda: fits.friction_angles(c["sigma1"], c["sigma3"], eps1=e1)),
                      ("psi", lambda: fits.dilatancy_angle(e1, ev, dim=dim)),
                      ("E50", lambda: fits.secant_modulus_e50(e1, q))):
        try:
            fit = call()
        except ValueError as exc:     # a curve too short, or without a rising branch
            out[f"{key}_fit_error"] = str(exc)
            continue
        if key == "phi":
            out.update(phi_peak_deg=fit["phi_peak_deg"], phi_residual_deg=fit["phi_residual_deg"])
        elif key == "psi":
            out["psi_deg"] = fit["psi_deg"]
        else:
            out["E50"] = fit["E50"]
    return out


def run_summary(case: dict, test) -> dict:
    """The test's summary, completed with the peak and fits where it lacks them."""
    s = test.summary()
    if case["test"]["type"] in COMPRESSION and "q_peak" not in s:
        s.update(_peak_and_fits(test, case["dim"]))
    return s


def _result_row(case: dict, run: Run, summary: dict, report: dict) -> dict:
    kind = case["test"]["type"]
    keys = RESULT_KEYS["compression" if kind in COMPRESSION else kind]
    row = {"run": run.label}
    if run.pressure is not None:
        row["sigma3" if kind in COMPRESSION else "pressure"] = run.pressure
    flat = {**summary, **{("breakages" if k == "events" else k): v
                          for k, v in summary.get("breakage", {}).items()}}
    row.update({k: flat.get(k) for k in keys if k in flat})
    row.update(porosity=report.get("porosity"), void_ratio=report.get("void_ratio"),
               CN=report.get("CN"))
    return row


def envelope(rows: list[dict]) -> dict:
    """Mohr-Coulomb envelope through the peak states (seed 001 eq. 3); through the
    origin (c = 0) when there is one pressure only."""
    from ..calibrate import fits

    peaks = [(r["sigma1_at_q_peak"], r["sigma3_at_q_peak"], r["sigma3"]) for r in rows
             if r.get("sigma1_at_q_peak") is not None]
    if not peaks:
        return {"error": "no peak state"}
    s1, s3, nominal = (np.array(v, float) for v in zip(*peaks))
    try:
        fit = fits.mohr_coulomb_envelope(s1, s3, cohesion=len(peaks) > 1)
    except ValueError as exc:
        return {"error": str(exc)}
    return {"c": fit["c"], "phi_deg": fit["phi_deg"], "r2": fit.r2, "points": len(peaks),
            "sigma1": s1.tolist(), "sigma3": s3.tolist(), "sigma3_target": nominal.tolist()}


# ---------------------------------------------------------------------- plots
def _has_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _compression_plots(out: Path, case: dict, tests: list, labels: list[str], env: dict) -> list[str]:
    curves, ratios = {}, {}
    for test, label in zip(tests, labels):
        c = _shear_rows(test)
        if len(c.get("eps1", ())) < 2:
            continue
        curves[label] = {"eps1": c["eps1"], "q": c["q"], "eps_v": c["eps_v"]}
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios[label] = {"eps1": c["eps1"], "ratio": np.where(c["p"] > 0, c["q"] / c["p"], np.nan)}
    if not curves:
        return []
    name = case["name"]
    tio.plot_triaxial(out / "q_eps1.png", curves, title=f"{name}: {case['test']['type']}")
    tio.plot_stress_ratio(out / "stress_ratio.png", ratios, title=name)
    made = ["q_eps1.png", "stress_ratio.png"]
    if "c" in env:
        tio.plot_mohr_circles(out / "mohr.png", env["sigma1"], env["sigma3"], cohesion=env["c"],
                              phi_deg=env["phi_deg"],
                              labels=[f"sigma3 = {_kpa(s)} kPa" for s in env["sigma3_target"]],
                              title=f"{name}: peak states")
        made.append("mohr.png")
    return made


def make_plots(out: Path, case: dict, tests: list, labels: list[str], env: dict) -> list[str]:
    """The standard plots of the case's test; returns the file names written."""
    kind = case["test"]["type"]
    if kind in COMPRESSION:
        return _compression_plots(out, case, tests, labels, env)
    test = tests[0]
    if kind == "oedometer":
        test.plot(out / "e_log_sigma.png")
        return ["e_log_sigma.png"]
    test.plot(out)           # hysteresis.png, plastic_strain.png (with the eq. 8 fit)
    return [p for p in ("hysteresis.png", "plastic_strain.png") if (out / p).is_file()]


# ---------------------------------------------------------------------- running
def _clear_outputs(out: Path, runs: list[Run]):
    """Remove snapshots an earlier run left (the new ones may be fewer)."""
    for run in runs:
        for path in (out / run.label).rglob("snap_*.png"):   # the cyclic reference test's too
            path.unlink()
    for name in ("q_eps1.png", "stress_ratio.png", "mohr.png", "e_log_sigma.png", "hysteresis.png",
                 "plastic_strain.png"):
        (out / name).unlink(missing_ok=True)


def _describe_run(run: Run) -> str:
    return run.label.replace("_", " = ", 1).replace("kPa", " kPa") if run.pressure else run.label


def run_lab_case(case: dict, out_dir, arch: str | None = None, log=None) -> dict:
    """Run a resolved lab case and write its outputs in ``out_dir``; returns the summary.

    Raises ``CaseError`` for problems in the input and ``SimulationError`` when a
    phase cannot finish (a consolidation or a stage that never settles)."""
    from ..core import SimulationError
    from .protocol import ProtocolError

    if case["test"]["type"] == "crushing":     # clusters of its own, no sample to prepare
        from .crushing import run_crushing_case

        return run_crushing_case(case, out_dir, arch=arch, log=log)
    if case["test"]["type"] == "particle_crushing":     # single spheres of its own
        from .particle_crushing import run_particle_crushing_case

        return run_particle_crushing_case(case, out_dir, arch=arch, log=log)
    log = log or (lambda message: None)
    t_start = _time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = plan_runs(case)
    _clear_outputs(out, runs)
    write_resolved(out, case)
    sample, porosity = build_sample(case, arch)
    w = sample.world
    timings = {"build_s": _time.perf_counter() - t_start}
    try:
        try:
            t0 = _time.perf_counter()
            densified = densify(case, sample, porosity)
            timings["densify_s"] = _time.perf_counter() - t0
            densify_steps = w.step_count
            saved = sample.save()
            tests, records = [], []
            for k, run in enumerate(runs):
                log(f"{case['name']}: {case['test']['type']}, {_describe_run(run)} ({k + 1}/{len(runs)})")
                if k:
                    sample.restore(saved)
                records.append(_run_one(case, sample, run, densified, out, tests))
        except ProtocolError as exc:
            raise SimulationError(str(exc)) from None
        rows = [_result_row(case, run, rec["summary"], rec["preparation"])
                for run, rec in zip(runs, records)]
        env = envelope(rows) if case["test"]["type"] in COMPRESSION else None
        plots = []
        if case["output"]["plots"]:
            if _has_matplotlib():
                plots = make_plots(out, case, tests, [_describe_run(r) for r in runs], env or {})
            else:
                log("matplotlib is not installed: plots skipped (pip install 'tidem[plot]')")
        timings["total_s"] = _time.perf_counter() - t_start
        summary = {"case": case["name"], "test": case["test"]["type"], "dim": case["dim"],
                   "n_particles": w.n, "n_clumps": w.n_clumps, "dt": w.dt,
                   "steps": densify_steps + sum(sum(r["steps"].values()) for r in records),
                   "specimen": {"shape": case["specimen"]["shape"], "size": case["specimen"]["size"],
                                "target_porosity": porosity, "densified_porosity": densified},
                   "results": rows, "envelope": env, "plots": plots, "runs": records,
                   "wall_seconds": round(timings["total_s"], 3),
                   "timings": {k: round(v, 3) for k, v in timings.items()},
                   "arch": w.arch, "tidem_version": __version__}
        return write_summary(out, summary)
    finally:
        w.destroy()


def write_resolved(out: Path, case: dict) -> None:
    """``case.resolved.yaml``: the case as run, which runs again as it is."""
    tio.atomic_write_text(out / "case.resolved.yaml",
                          "# the case as run: defaults filled, --smoke and --set applied\n"
                          + yaml.safe_dump(case, sort_keys=False, default_flow_style=None))


def write_summary(out: Path, summary: dict) -> dict:
    """``summary.json`` in plain JSON types; returns the summary as written."""
    summary = tio.jsonable(summary)
    tio.atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _run_one(case: dict, sample, run: Run, densified: float, out: Path, tests: list) -> dict:
    w = sample.world
    t0, step0 = _time.perf_counter(), w.step_count
    report = consolidate(case, sample, run.stress, densified)
    t1, step1 = _time.perf_counter(), w.step_count
    test = make_test(case, sample, run)
    crushing = start_breakage(case, sample)
    watch = watch_clusters(sample, test)
    try:
        test.run(out / run.label)
    finally:
        if crushing is not None:
            crushing[0].detach()
    summary = run_summary(case, test)
    if crushing is not None:
        summary["breakage"] = breakage_summary(*crushing)
    if watch is not None:
        summary["breakage"] = watch.summary()
    tests.append(test)
    return {"label": run.label, "folder": run.label, "pressure": run.pressure,
            "consolidation_stress": run.stress, "strain_rate": getattr(test, "strain_rate", None),
            "preparation": report, "summary": summary,
            "steps": {"consolidation": step1 - step0, "test": w.step_count - step1},
            "seconds": {"consolidation": round(t1 - t0, 3),
                        "test": round(_time.perf_counter() - t1, 3)}}
