"""Triaxial compression (3D): lateral walls servo-controlled to sigma3,
strain-controlled platens, optional unloading and reloading.

Two cells:

* a cylinder (seed 001 §4.2, seed 003 §2.3; :func:`tidem.generate.prep.cylinder_sample`):
  the lateral wall is servoed radially to sigma3 (seed 001 eq. 9-14) between two
  platens; sigma1 is the platens' force over the current cross-section pi R^2,
  sigma3 the radial force on the cylinder over its lateral area 2 pi R H (eq. 4-5);
* a cube in six walls (seed 002 §2.3; :func:`tidem.generate.prep.box_sample`):
  the four side walls are each servoed to sigma3.

The lateral walls are rigid (their contact stiffness that of the platens: a wall
of the particles' own stiffness) or, with ``membrane_stiffness``, a fraction of it
(seed 003: "the stiffness of the cylindrical wall is set to 5 % of the stiffness
of particles to simulate the flexible membrane"), see :func:`use_membrane`.

Phases: ``consolidate`` (every wall servoed to sigma3 until each holds it within
0.5 %, seed 003 §2.3; skipped with ``consolidate=False``), ``shear`` (the platens
approach each other at ``strain_rate`` times the height at the start of
shearing: each at half that speed, or with ``platens="top"`` the top one alone)
until ``max_strain``, or a drop of ``peak_drop`` below the peak stress ratio, or
``post_peak_strain`` beyond the strain at the peak.  With ``unload_at`` (seed 001
§4.3, loading-unloading triaxial): at that axial strain the platens reverse
(``unload``) until sigma1 is back to ``unload_to`` (default sigma3: q = 0), then
move in again (``reload``) to the end of the test.

History columns: those of :class:`~tidem.lab.biaxial.AxialCompression` (``eps1``,
``eps1_mid``, ``eps3``, ``eps_v`` from the current volume pi R^2 H or the box's,
``sigma1`` over the current cross-section, ``sigma3`` over the current lateral
area, ``q``, ``p = (sigma1 + 2 sigma3)/3``, ``stress_ratio``, ``lw_sigma1``,
``lw_sigma3``, ``CN``, ``CN_eff``, ``porosity``, ``porosity_eff``, ``void_ratio``,
``fabric_anisotropy``, ``I``, one stress column per wall), plus ``eps3_mid``
(seed 001 eq. 8) and ``eta = q/p``.
"""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .biaxial import AxialCompression
from .protocol import Phase, consolidation_phase

MEMBRANE = "membrane"        # name of the lateral walls' material made by use_membrane
PLATEN_MODES = ("top", "both")


# ---------------------------------------------------------------------- membrane
def _stiffness_giving(pair_value: float, particle: float, rule: str) -> float:
    """The wall property b whose pair value with ``particle`` a is ``pair_value``
    under the engine's rule (tidem.core.contact.linear.pair_table): harmonic mean
    2ab/(a+b) for contact and modulus stiffness, series ab/(a+b) for series."""
    a, c = float(particle), float(pair_value)
    denom = (2.0 * a - c) if rule != "series" else (a - c)
    if not denom > 0:
        raise ValueError(f"membrane: no wall stiffness gives a contact stiffness of {c:g} "
                         f"with a particle of {a:g} ({rule} rule)")
    return c * a / denom


def membrane_props(particle: dict, wall: dict, fraction: float) -> dict:
    """Stiffness properties of a membrane material: the particle-membrane contact
    stiffness (kn and ks) is ``fraction`` times the particle-``wall`` one.

    ``particle`` and ``wall`` are resolved material dicts (``World.materials``);
    the membrane keeps the wall's stiffness mode."""
    if not fraction > 0:
        raise ValueError(f"membrane_stiffness must be > 0, got {fraction}")
    mode = wall["stiffness"]
    if mode == "modulus":
        # contact kn = pi R^2 H(E_p, E_w) / (R1 + R2): the moduli combine harmonically
        e = 2.0 * particle["modulus"] * wall["modulus"] / (particle["modulus"] + wall["modulus"])
        return {"modulus": _stiffness_giving(fraction * e, particle["modulus"], "contact"),
                "stiffness_ratio": wall["stiffness_ratio"]}
    rule = "series" if "series" in (mode, particle["stiffness"]) else "contact"
    out = {}
    for key in ("kn", "ks"):
        a, w = particle[key], wall[key]
        pair = a * w / (a + w) if rule == "series" else 2.0 * a * w / (a + w)
        out[key] = _stiffness_giving(fraction * pair, a, rule)
    return out


def use_membrane(sample, stiffness: float | None, name: str = MEMBRANE) -> int | None:
    """Give the specimen's lateral walls a membrane of ``stiffness`` times the
    platens' contact stiffness (1: rigid, as the platens; seed 003: 0.05).

    The lateral walls get their own material ``name`` (a copy of the platens'
    material, frictionless as they are, with the stiffness of :func:`membrane_props`).
    Call it before the first run: a material added after the step kernel is
    compiled makes the World compile it again.  Later calls only change the
    material's stiffness (no recompile).  ``stiffness=None`` puts the platens'
    material back.  Returns the membrane's material id (None when rigid by default)."""
    w, sp = sample.world, sample.specimen
    platen_mat = w.wall_specs[sp.axial_walls[0]]["material"]
    if stiffness is None:
        for k in sp.lateral_walls:
            w.set_wall_material(k, platen_mat)
        sample.servo.update_particles()
        return None
    wall = w.materials[platen_mat]
    particle = w.materials[w.material_id(sample.material)]
    props = membrane_props(particle, wall, stiffness)
    if any(m["name"] == name for m in w.materials):
        w.set_material(name, **props)
    else:
        base = {key: wall[key] for key in ("density", "friction", "damping_ratio", "stiffness")}
        w.add_material(name, **{**base, **props})
    mid = w.material_id(name)
    for k in sp.lateral_walls:
        w.set_wall_material(k, mid)
    sample.servo.update_particles()
    return mid


# ---------------------------------------------------------------------- the test
class Triaxial(AxialCompression):
    """Triaxial test on a 3D cylinder or box sample (:mod:`tidem.generate.prep`).

    >>> t = Triaxial(sample, sigma3=100e3, strain_rate=0.5, max_strain=0.1,
    ...              membrane_stiffness=0.05)
    >>> h = t.run("out/triaxial")   # history.csv, snapshots/, summary.json, triaxial.png
    >>> s = t.summary(); s["q_peak"], s["phi_peak_deg"], s["psi_deg"], s["E50"]

    Besides the options of :class:`~tidem.lab.biaxial.AxialCompression`
    (``peak_drop``, ``post_peak_strain``, ``consolidate``, ``tol``, ``ramp_steps``,
    ``history_every``, ``check_every``, ``servo_cap``, ``quasi_static_I`` ...):
    ``platens`` ("both": each platen moves at half the speed, seeds 002 and 003;
    "top": the bottom one stays), ``membrane_stiffness`` (:func:`use_membrane`;
    None keeps the lateral walls as they are), ``unload_at`` (axial strain),
    ``unload_to`` (axial stress, default sigma3) and ``unload_rate`` (default
    ``strain_rate``) for the unload-reload loop of seed 001, ``plot`` (PNGs at the end).
    """

    name = "triaxial"

    def __init__(self, sample, sigma3: float, strain_rate: float, max_strain: float = 0.1, *,
                 unload_at: float | None = None, unload_to: float | None = None,
                 unload_rate: float | None = None, platens: str = "both",
                 membrane_stiffness: float | None = None, plot: bool = True, **options):
        sp = sample.specimen
        if sample.world.dim != 3 or sp.kind not in ("cylinder", "box"):
            raise ValueError("triaxial: needs a 3D cylinder or box sample (tidem.generate.prep)")
        if sp.kind == "box" and sp.axial_axis != 2:
            raise ValueError("triaxial: the box's axial axis must be z (platens zmin, zmax)")
        super().__init__(sample, sigma3, strain_rate, max_strain=max_strain, **options)
        if unload_at is not None and not 0 < unload_at < self.max_strain:
            raise ValueError(f"triaxial: unload_at must be in (0, max_strain = {self.max_strain}), "
                             f"got {unload_at}")
        if unload_to is not None and not unload_to >= 0:
            raise ValueError(f"triaxial: unload_to must be >= 0 [Pa], got {unload_to}")
        if unload_rate is not None and not unload_rate > 0:
            raise ValueError(f"triaxial: unload_rate must be > 0, got {unload_rate}")
        if platens not in PLATEN_MODES:
            raise ValueError(f"triaxial: platens {platens!r} is not one of {', '.join(PLATEN_MODES)}")
        self.unload_at = unload_at
        self.unload_to = self.sigma3 if unload_to is None else float(unload_to)
        self.unload_rate = self.strain_rate if unload_rate is None else float(unload_rate)
        self.platen_mode = platens
        self.membrane_stiffness = membrane_stiffness
        self.make_plot = plot
        if membrane_stiffness is not None:
            use_membrane(sample, membrane_stiffness)

    # ------------------------------------------------------------------ phases
    def phases(self):
        """A generator: whether the unload phases run is decided when the shear ends
        (a test that ends by its peak drop before ``unload_at`` is not unloaded)."""
        self.state["finished"] = False
        if self.do_consolidate:
            yield consolidation_phase(self.sigma3, tol=self.tol, max_steps=self.consolidation_steps)
        unload = self.unload_at is not None
        yield Phase("shear", enter=self._start_shear, each=self._ramp,
                    done=lambda t: self._loading_done(self.unload_at if unload else None),
                    info={"sigma3": self.sigma3, "strain_rate": self.strain_rate,
                          "platens": self.platen_mode})
        if unload and not self.state["finished"]:
            yield Phase("unload", enter=self._start_unload, done=self._unload_done,
                        info={"unload_at": self.unload_at, "unload_to": self.unload_to,
                              "unload_rate": self.unload_rate})
            yield Phase("reload", enter=self._start_reload, done=lambda t: self._loading_done(None),
                        info={"strain_rate": self.strain_rate})

    def _platen_velocity(self, k: int, rate: float, ramp: bool = True) -> np.ndarray:
        """Velocity of platen k for an axial strain rate (positive: compression),
        reached linearly over ``ramp_steps`` (no impulsive start)."""
        sp = self.specimen
        share = 0.5 if self.platen_mode == "both" else (1.0 if k == self.platens[1] else 0.0)
        speed = share * rate * sp.axial_length(self.lengths0)
        if ramp and self.ramp_steps > 0:
            speed *= min(1.0, (self.steps_in_phase + 0.5 * self.check_every) / self.ramp_steps)
        return speed * sp.direction(k)     # the inward normal: compression

    def _set_platens(self, rate: float, ramp: bool = True):
        for k in self.platens:
            self.world.set_wall_velocity(k, self._platen_velocity(k, rate, ramp))

    def _ramp(self, test):
        if self.steps_in_phase <= self.ramp_steps + self.check_every:
            self._set_platens(self.strain_rate)

    def _start_shear(self, test):
        super()._start_shear(test)          # lateral walls servoed, platens released
        self._set_platens(self.strain_rate)
        self.state.update(q_peak=-math.inf, eps1_virgin=0.0, loading_phases=[self.phase_index])
        self.record()                       # the origin of the curves: eps1 = 0, q ~ 0

    def _start_unload(self, test):
        self._set_platens(-self.unload_rate, ramp=False)
        self.state["unload_phase"] = self.phase_index
        self.state["eps1_unload"] = self._wall_state()[0]

    def _start_reload(self, test):
        self._set_platens(self.strain_rate, ramp=False)
        self.state["loading_phases"].append(self.phase_index)

    def _wall_state(self):
        """(eps1, sigma1, sigma3) now, from wall forces and positions only (cheap)."""
        sp, servo = self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        eps1 = float(M.engineering_strain(sp.axial_length(lengths), sp.axial_length(self.lengths0)))
        return (eps1, servo.stress(self.platens, forces, areas),
                servo.stress(self.laterals, forces, areas))

    def _loading_done(self, limit: float | None) -> bool:
        eps1, s1, s3 = self._wall_state()
        ratio = s1 / s3 if s3 > 0 else math.nan
        st = self.state
        st["checks"].append((self.world.step_count, eps1, ratio, s3))
        if eps1 < st["eps1_virgin"]:        # reloading below the first loading curve
            return False
        st["eps1_virgin"] = eps1
        if ratio > st["peak"]:
            st["peak"], st["eps1_peak"] = ratio, eps1
        st["q_peak"] = max(st["q_peak"], s1 - s3)
        if limit is not None and eps1 >= limit:
            return True                      # on to the unloading
        ended = eps1 >= self.max_strain
        if self.post_peak_strain is not None and eps1 - st["eps1_peak"] >= self.post_peak_strain:
            ended = True
        if self.peak_drop is not None and ratio < (1.0 - self.peak_drop) * st["peak"]:
            ended = True
        st["finished"] = ended
        return ended

    def _unload_done(self, test) -> bool:
        eps1, s1, _ = self._wall_state()
        return s1 <= self.unload_to or eps1 <= 0.0

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        """AxialCompression's row, plus ``eps3_mid`` (seed 001 eq. 8) and ``eta = q/p``."""
        row = super().measure()
        sp = self.specimen
        row["eps3_mid"] = float(np.mean(M.midpoint_strain(sp.lateral_lengths(),
                                                          sp.lateral_lengths(self.lengths0))))
        row["eta"] = row["q"] / row["p"] if row["p"] > 0 else math.nan
        return row

    # ------------------------------------------------------------------ results
    def _shearing_phases(self) -> set:
        return set(self.state.get("loading_phases", [])) | (
            {self.state["unload_phase"]} if "unload_phase" in self.state else set())

    def loading_curve(self) -> dict:
        """History rows of the first loading (virgin) curve: the shear phase and the
        part of the reload beyond the strain of unloading (eps1 increasing)."""
        loading = self.state.get("loading_phases", [])
        rows, top = [], -math.inf
        for row in self.rows:
            if row["phase"] in loading and row["eps1"] > top:
                rows.append(row)
                top = row["eps1"]
            elif row["phase"] == self.state.get("unload_phase"):
                top = max(top, row["eps1"])
        if not rows:
            return {}
        return {key: np.array([row[key] for row in rows]) for key in rows[0]}

    def summary(self) -> dict:
        """AxialCompression's summary (peak stress ratio, servo accuracy from the
        checks every ``check_every`` steps of loading), plus: peak q and the
        stresses there, strength, dilatancy and moduli of the loading curve
        (:mod:`tidem.calibrate.fits`), Love-Weber against the walls over every
        shearing phase (rows with I < ``quasi_static_I``), and for an unloading its
        plastic strain, unload-reload modulus and loop area."""
        out = super().summary()
        checks = np.array(self.state.get("checks", []), float).reshape(-1, 4)
        if not len(checks):
            return out
        q = checks[:, 3] * (checks[:, 2] - 1.0)          # s1 - s3 = s3 (ratio - 1)
        iq = int(np.nanargmax(q))
        out.update(sigma3=self.sigma3, membrane_stiffness=self.membrane_stiffness,
                   platens=self.platen_mode, q_peak=float(q[iq]),
                   eps1_at_q_peak=float(checks[iq, 1]),
                   sigma1_at_q_peak=float(q[iq] + checks[iq, 3]),
                   sigma3_at_q_peak=float(checks[iq, 3]),
                   sigma3_mean=float(checks[:, 3].mean()))
        out.update(self._love_weber_summary(checks[int(np.nanargmax(checks[:, 2])), 0]))
        out.update(self._fits())
        if "unload_phase" in self.state:
            out.update(self._unload_summary())
        return out

    def _love_weber_summary(self, step_at_peak: float) -> dict:
        phases = self._shearing_phases()
        rows = [row for row in self.rows if row["phase"] in phases and row["I"] < self.quasi_static_I]
        err = np.array([[abs(row["lw_sigma1"] / row["sigma1"] - 1.0),
                         abs(row["lw_sigma3"] / row["sigma3"] - 1.0)] for row in rows]).reshape(-1, 2)
        to_peak = [i for i, row in enumerate(rows) if row["step"] <= step_at_peak]
        return {"love_weber_error_max": float(err.max()) if len(err) else math.nan,
                "love_weber_error_sigma1_max": float(err[:, 0].max()) if len(err) else math.nan,
                "love_weber_error_sigma3_max": float(err[:, 1].max()) if len(err) else math.nan,
                "love_weber_error_max_to_peak": float(err[to_peak].max()) if to_peak else math.nan,
                "quasi_static_rows": len(rows)}

    def _fits(self) -> dict:
        from ..calibrate import fits

        c = self.loading_curve()
        out = {"phi_peak_deg": math.nan, "phi_residual_deg": math.nan, "psi_deg": math.nan,
               "E50": math.nan, "E_i": math.nan, "eps_v_max_contraction": math.nan}
        if len(c.get("eps1", ())) < 3:
            return out
        e1, q, ev = c["eps1"], c["q"], c["eps_v"]
        imax = int(np.argmax(ev))
        out.update(eps_v_max_contraction=float(ev[imax]), eps1_at_max_contraction=float(e1[imax]),
                   eps_v_end=float(ev[-1]))
        for key, call in (("phi", lambda: fits.friction_angles(c["sigma1"], c["sigma3"], eps1=e1)),
                          ("psi", lambda: fits.dilatancy_angle(e1, ev, dim=3)),
                          ("E50", lambda: fits.secant_modulus_e50(e1, q)),
                          ("E_i", lambda: fits.initial_tangent_modulus(e1, q))):
            try:
                fit = call()
            except ValueError as err:      # a curve too short or without a rising branch
                out[f"{key}_fit_error"] = str(err)
                continue
            if key == "phi":
                out["phi_peak_deg"] = fit["phi_peak_deg"]
                out["phi_residual_deg"] = fit["phi_residual_deg"]
            elif key == "psi":
                out["psi_deg"] = fit["psi_deg"]
            else:
                out[key] = fit[key]
        return out

    def _unload_summary(self) -> dict:
        """Seed 001 §4.3: the residual (plastic) strain after unloading, the unload
        modulus and the area of the loop (tidem.calibrate.fits.cyclic_measures)."""
        from ..calibrate import fits

        u = self.state["unload_phase"]
        rows = [row for row in self.rows if row["phase"] in self._shearing_phases()]
        e1 = np.array([row["eps1"] for row in rows])
        q = np.array([row["q"] for row in rows])
        cycle = np.array([1 if row["phase"] <= u else 2 for row in rows])
        end = [row for row in rows if row["phase"] == u][-1]
        out = {"eps1_unload": self.state.get("eps1_unload", math.nan),
               "eps1_unloaded": end["eps1"], "q_unloaded": end["q"]}
        try:
            cm = fits.cyclic_measures(e1, q, cycle)
        except ValueError as err:
            out["unload_fit_error"] = str(err)
            return out
        out.update(plastic_strain=float(cm.plastic[0]), E_ur=float(cm.resilient_modulus[0]),
                   loop_area=float(cm.loop_area[0]))
        return out

    # ------------------------------------------------------------------ output
    def run(self, out_dir=None) -> dict:
        result = super().run(out_dir)
        if self.out is not None and self.make_plot and self.rows:
            self.plot(self.out)
        return result

    def plot(self, out_dir):
        """``triaxial.png`` (q and eps_v against eps1) and ``stress_ratio.png`` (q/p)."""
        from pathlib import Path

        from .. import io as tio

        out = Path(out_dir)
        h = self.history()
        on = np.isin(h["phase"], sorted(self._shearing_phases()))
        label = f"sigma3 = {self.sigma3 / 1e3:.4g} kPa"
        tio.plot_triaxial(out / "triaxial.png",
                          {label: {"eps1": h["eps1"][on], "q": h["q"][on], "eps_v": h["eps_v"][on]}},
                          title=self.name)
        tio.plot_stress_ratio(out / "stress_ratio.png",
                              {label: {"eps1": h["eps1"][on], "ratio": h["eta"][on]}})


def failure_envelope(tests, path=None, cohesion: bool = True) -> dict:
    """Mohr-Coulomb envelope (seed 001 eq. 3) through the peak states of triaxial
    tests at several confining pressures (tidem.calibrate.fits.mohr_coulomb_envelope);
    with ``path``, the Mohr circles and the envelope as a PNG."""
    from ..calibrate import fits

    peaks = []
    for t in tests:
        s = t.summary()
        peaks.append((s["sigma1_at_q_peak"], s["sigma3_at_q_peak"]))
    s1, s3 = (np.array(v) for v in zip(*peaks))
    fit = fits.mohr_coulomb_envelope(s1, s3, cohesion=cohesion and len(peaks) > 1)
    if path is not None:
        from .. import io as tio

        tio.plot_mohr_circles(path, s1, s3, cohesion=fit["c"], phi_deg=fit["phi_deg"],
                              labels=[f"sigma3 = {v / 1e3:.4g} kPa" for v in s3])
    return {"c": fit["c"], "phi_deg": fit["phi_deg"], "sigma1": s1.tolist(), "sigma3": s3.tolist()}
