"""Weibull statistics of crushable spheres: many single particles crushed between
platens, each breaking by fragment replacement (seed 003 §2.2, :mod:`tidem.breakage.frm`).

The lab case ``test: {type: particle_crushing}`` lays ``per_size`` spheres of each
diameter out in rows (:func:`tidem.lab.crushing.arrange`: one station, one pair of
platens, per size) and closes the platens (:class:`tidem.lab.crushing.CrushingTest`)
while the fragment replacement checks every sphere's stress.

Strength measure.  A sphere squeezed by two platens with force F has the Bagi stress
(seed 003 eq. 4) sigma_zz = 2 F r / V, so its octahedral shear stress (eq. 3) is
q = sqrt(2) / (2 pi) F / r^2: eq. 5's crushing strength F_f / d^2 up to a constant
(:func:`tidem.breakage.frm.crushing_force`).  The q at which a sphere broke (the
check after it passed its strength) is its measured crushing strength; the
survival curve of each size is fitted by the Weibull law (eq. 6 at one size,
:func:`tidem.calibrate.fits.fit_weibull`: modulus m, characteristic strength), and
the characteristic strengths against size give the size-effect exponent
``-d ln sigma_0 / d ln d = n_d / m``.  The crushing load of each sphere by the
platens' peak-and-drop criterion, turned into q by the same relation, is reported
beside it as a check that the platens see what the stress check saw.

The platens close at the speed that raises q of the smallest spheres by
``load_step`` of their characteristic strength between two stress checks (two
contacts of stiffness kn in series: F = kn u / 2), the resolution of the measure.

Outputs: ``results.csv`` (one row per broken sphere: size, q at breaking, drawn
strength, crushing load), ``crushing/`` (the platens' history, results and summary),
``survival.png`` (survival against strength per size, the fits and the input law),
``force_displacement.png`` and ``summary.json``.
"""

from __future__ import annotations

import csv
import io as _io
import math
import time as _time
from pathlib import Path

import numpy as np

__all__ = ["run_particle_crushing_case", "closing_speed", "size_exponent", "fragment_remover"]


def closing_speed(load_step: float, strength: float, radius: float, kn: float, dt: float,
                  check_every: int, dim: int = 3) -> float:
    """Platen closing speed that raises q of a sphere of ``radius`` by
    ``load_step x strength`` every ``check_every`` steps of ``dt``: with both
    contacts of stiffness ``kn`` in series a closure u carries F = kn u / 2."""
    from ..breakage.frm import crushing_force

    return 2.0 * crushing_force(load_step * strength, radius, dim) / kn / (check_every * dt)


def size_exponent(diameters, sigma0) -> float:
    """-slope of ln sigma_0 against ln d (least squares): eq. 5-6's n_d / m."""
    d, s = np.log(np.asarray(diameters, float)), np.log(np.asarray(sigma0, float))
    return float(-np.polyfit(d, s, 1)[0])


def fragment_remover(frm):
    """A World callback (``world.add_callback(fragment_remover(frm), every=...)``) that
    removes the fragments of every breakage of ``frm`` since its last call."""
    seen = [len(frm.events)]

    def remove(world):
        new = frm.events[seen[0]:]
        seen[0] = len(frm.events)
        if new:
            world.remove_particles(np.concatenate([e["fragments"] for e in new]))
    return remove


def run_particle_crushing_case(case: dict, out_dir, arch: str | None = None, log=None) -> dict:
    """Run a resolved ``particle_crushing`` case and write its outputs in ``out_dir``
    (the module's doc); returns the summary."""
    from .. import __version__
    from ..breakage import WeibullStrength
    from ..breakage.apollonian import fragment_set
    from ..breakage.frm import crushing_force
    from ..calibrate.fits import fit_weibull
    from ..core import World
    from ..io import CaseError
    from .cases import _has_matplotlib, _material_kwargs, fragment_replacement, write_resolved, write_summary
    from .crushing import CrushingTest, PeakDrop, arrange

    log = log or (lambda message: None)
    t_start = _time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("survival.png", "force_displacement.png", "results.csv"):
        (out / name).unlink(missing_ok=True)
    write_resolved(out, case)
    t, b, dim = case["test"], case["breakage"], case["dim"]
    material = _material_kwargs(case, t["material"])
    if material.get("stiffness", "contact") != "contact":
        raise CaseError("materials", "a particle_crushing test sets its speed from the contact "
                                      "stiffness kn: use stiffness: contact")
    sizes = np.asarray(t["sizes"], float)
    radii = np.repeat(0.5 * sizes, t["per_size"])
    specs = [(np.zeros((1, dim)), np.array([r])) for r in radii]
    layout = arrange(specs, dim, station_tolerance=0.15)      # one station per size
    law = WeibullStrength(m=b["m"], sigma0=b["sigma0"], d0=b["d0"], n_d=b["n_d"])
    k = len(fragment_set(dim)[1])
    w = World(dim=dim, domain=layout.domain, gravity=np.zeros(dim),
              local_damping=case["engine"]["local_damping"], dt_safety=case["engine"]["dt_safety"],
              arch=arch or case["arch"], seed=case["seed"],
              # every sphere breaks once and its removed fragments keep their ids: room for
              # all of them from the start (growing the containers compiles the kernels again),
              # and list slots for a fragment's siblings and a neighbour's fragments (the
              # apart spheres alone would get the fewest, and the first breakage a new list)
              capacity=len(radii) * k + 16, neighbor_slots=2 * k)
    try:
        props = dict(material)
        name = props.pop("name")
        w.add_material(name, **props)
        ids = [w.add_particles(x, r, material=name) for x, r in zip(layout.positions, layout.radii)]
        members = [np.atleast_1d(np.asarray(i, np.int64)) for i in ids]
        dt = w.dt_safety * w.critical_timestep() if w.dt is None else w.dt
        r_small = 0.5 * float(sizes.min())
        speed = closing_speed(t["load_step"], float(law.characteristic(2 * r_small)), r_small,
                              material["kn"], dt, b["check_every"], dim)
        test = CrushingTest(w, members, layout=layout, speed=speed, platen_material=name,
                            criterion=PeakDrop(t["drop"], 0.0, 0.0), sample_every=t["sample_every"],
                            max_strain=t["max_strain"], max_steps=10**8)
        if t["remove_fragments"]:
            # the fragments may not grow into the free space of their removed siblings
            b = {**b, "growth": "full"}
        frm = fragment_replacement(w, b, name, case["seed"])
        frm.attach()
        if t["remove_fragments"]:
            w.add_callback(fragment_remover(frm), every=b["check_every"])
        log(f"{case['name']}: crushing {len(radii)} spheres at d = "
            f"{', '.join(f'{1e3 * d:g}' for d in sizes)} mm")
        crushing = test.run(out / "crushing", plot=False)
        res = test.results()
        ev = frm.events_table()
        first = np.isin(ev["parent"], np.concatenate(members)) & (ev["generation"] == 0)
        by_parent = {int(p): k for k, p in enumerate(ev["parent"]) if first[k]}
        spec_of = {int(m[0]): k for k, m in enumerate(members)}
        rows, fits = [], []
        for d in sizes:
            on = [k for k in range(len(members)) if math.isclose(res["size"][k], d, rel_tol=1e-9)]
            broke = [k for k in on if int(members[k][0]) in by_parent]
            q = np.array([ev["q"][by_parent[int(members[k][0])]] for k in broke])
            # the platens' crushing load as a q (the same relation): a check of the measure
            ratio = [res["crushing_load"][k] / crushing_force(1.0, 0.5 * d, dim) / qk
                     for k, qk in zip(broke, q) if res["crushed"][k]]
            row = {"run": f"d_{1e3 * d:g}mm", "size": float(d), "specimens": len(on),
                   "broken": len(broke), "characteristic_input": float(law.characteristic(d))}
            if len(q) >= 3:
                f = fit_weibull(q)
                row.update(m=f["m"], sigma0=f["sigma0"], r2=f.r2)
                fits.append((d, f))
            if ratio:
                row["q_platen_over_q"] = float(np.median(ratio))
            rows.append(row)
        exponent = size_exponent([d for d, _ in fits], [f["sigma0"] for _, f in fits]) \
            if len(fits) > 1 else None
        _write_events(out / "results.csv", ev, first, spec_of, res)
        plots = []
        if case["output"]["plots"] and _has_matplotlib():
            test.plot(out / "force_displacement.png")
            plots.append("force_displacement.png")
            _plot_survival(out / "survival.png", ev, first, law, fits, case["name"])
            plots.append("survival.png")
        total = _time.perf_counter() - t_start
        summary = {"case": case["name"], "test": "particle_crushing", "dim": dim,
                   "n_particles": w.n, "dt": crushing["dt"], "steps": int(w.step_count),
                   "specimens": len(members), "results": rows,
                   "weibull_input": {"m": law.m, "sigma0": law.sigma0, "d0": law.d0, "n_d": law.n_d,
                                     "size_exponent": law.n_d / law.m},
                   "size_exponent": exponent, "load_step": t["load_step"], "speed": speed,
                   "breakage": frm.summary(), "crushing": {k: v for k, v in crushing.items()
                                                          if k != "results"},
                   "plots": plots, "wall_seconds": round(total, 3),
                   "timings": {"total_s": round(total, 3)}, "arch": w.arch,
                   "tidem_version": __version__}
        return write_summary(out, summary)
    finally:
        w.destroy()


def _write_events(path, ev, first, spec_of, res):
    """One row per first breakage of a crushed sphere."""
    from .. import io as tio

    buf = _io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["specimen", "diameter", "q", "strength", "step", "crushing_load", "crushed"])
    for k in np.flatnonzero(first):
        s = spec_of[int(ev["parent"][k])]
        wr.writerow([s, repr(float(ev["diameter"][k])), repr(float(ev["q"][k])),
                     repr(float(ev["strength"][k])), int(ev["step"][k]),
                     repr(float(res["crushing_load"][s])), int(res["crushed"][s])])
    tio.atomic_write_text(path, buf.getvalue())


def _plot_survival(path, ev, first, law, fits, name):
    """Survival against q per size: measured, the Weibull fit and the input law (eq. 6)."""
    from .. import io as tio

    samples, laws = {}, {}
    for d, f in fits:
        q = ev["q"][first & np.isclose(ev["diameter"], d, rtol=1e-9)]
        label = f"d = {1e3 * d:g} mm: {len(q)} crushed"
        samples[label] = q
        laws[label] = {f"fit: m = {f['m']:.3g}, sigma0 = {1e-6 * f['sigma0']:.3g} MPa": f.predict,
                       f"input: m = {law.m:g}, sigma0 = {1e-6 * float(law.characteristic(d)):.3g} MPa":
                       (lambda s, d=d: law.survival(s, d))}
    tio.plot_survival(path, samples, laws, title=f"{name}: survival of single spheres")
