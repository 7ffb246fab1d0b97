"""Strain-controlled compression under a servo-controlled confining stress.

:class:`AxialCompression` works on any specimen (2D box, 3D box, cylinder):
the lateral walls are servo-controlled to sigma3 (seed 001 eq. 9-14), the two
axial platens approach each other at a constant speed (frictionless walls by
default).  :class:`Biaxial` is its 2D form (four lines); a triaxial test is the
same on a 3D box or cylinder.

Phases: ``consolidate`` (every wall servoed to sigma3 until each holds it
within 0.5 %; skipped with ``consolidate=False``), then ``shear``: each platen
moves inwards at ``strain_rate * H0 / 2`` (H0 the height when shearing starts;
reached linearly over ``ramp_steps``), the lateral walls stay servoed to sigma3,
until ``max_strain``; or, with ``peak_drop``, once the stress ratio has fallen
that fraction below its peak; or, with ``post_peak_strain``, once the axial
strain exceeds the strain at the peak (so far) by that much.

History columns (compression positive; strains from the start of shearing):
``eps1`` (engineering axial strain), ``eps1_mid`` (seed 001 eq. 6-7), ``eps3``
(lateral, mean over the lateral sizes; eq. 8 for the cylinder's radius),
``eps_v``, ``sigma1`` and ``sigma3`` (wall stresses, seed 001 eq. 4-5: the
platens' and the lateral walls' summed force over their summed area),
``q = sigma1 - sigma3``, ``p`` (mean stress, (s1 + s3)/2 in 2D, (s1 + 2 s3)/3 in
3D), ``stress_ratio = sigma1/sigma3``, ``lw_sigma1``, ``lw_sigma3`` (Love-Weber
stress of the particles: axial, mean lateral), ``CN``, ``CN_eff``, ``porosity``,
``porosity_eff``, ``void_ratio``, ``fabric_anisotropy``, ``I`` (inertial number,
seed 003 §2.3, from the largest strain rate since the last row), and one stress
column ``sigma_<wall>`` per wall.
"""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .protocol import LabTest, Phase, consolidation_phase

# the lateral servo may strain the sample up to this many times the axial strain
# rate: a dense sample dilates, its lateral rate exceeds the axial one (2D at a
# dilatancy angle psi: (1 + sin psi) / (1 - sin psi), 1.8 at 17 deg), and more at
# the onset of a shear band; a capped servo cannot follow and sigma3 rises
LATERAL_RATE_CAP = 4.0


class AxialCompression(LabTest):
    """Drained compression of a sample (:mod:`tidem.generate.prep`) at constant
    confining stress ``sigma3`` [Pa] and axial ``strain_rate`` [1/s].

    >>> t = AxialCompression(sample, sigma3=100e3, strain_rate=0.01, max_strain=0.1)
    >>> h = t.run("out")     # history arrays; history.csv, snapshots/, summary.json
    >>> t.summary()["peak_stress_ratio"]
    """

    name = "compression"

    def __init__(self, sample, sigma3: float, strain_rate: float, max_strain: float = 0.1,
                 peak_drop: float | None = None, post_peak_strain: float | None = None,
                 consolidate: bool = True, tol: float = 0.005,
                 consolidation_steps: int = 200_000, history_every: int = 200,
                 check_every: int = 50, snapshot_every: int | None = None,
                 snapshot_field: str = "speed", servo_cap: float | None = None,
                 ramp_steps: int = 0, quasi_static_I: float = 1e-3,
                 lateral_rate_cap: float = LATERAL_RATE_CAP, damping_reference: bool = True):
        super().__init__(sample, history_every=history_every, snapshot_every=snapshot_every,
                         check_every=check_every, snapshot_field=snapshot_field)
        who = self.name
        if not sigma3 > 0:
            raise ValueError(f"{who}: sigma3 must be > 0, got {sigma3}")
        if not strain_rate > 0:
            raise ValueError(f"{who}: strain_rate must be > 0 (compression), got {strain_rate}")
        if not 0 < max_strain < 1:
            raise ValueError(f"{who}: max_strain must be in (0, 1), got {max_strain}")
        if peak_drop is not None and not 0 < peak_drop < 1:
            raise ValueError(f"{who}: peak_drop must be in (0, 1), got {peak_drop}")
        if post_peak_strain is not None and not post_peak_strain > 0:
            raise ValueError(f"{who}: post_peak_strain must be > 0, got {post_peak_strain}")
        if ramp_steps < 0:
            raise ValueError(f"{who}: ramp_steps must be >= 0, got {ramp_steps}")
        if not lateral_rate_cap > 0:
            raise ValueError(f"{who}: lateral_rate_cap must be > 0, got {lateral_rate_cap}")
        self.sigma3 = float(sigma3)
        self.strain_rate = float(strain_rate)
        self.max_strain = float(max_strain)
        self.peak_drop = peak_drop
        self.post_peak_strain = post_peak_strain
        self.do_consolidate = consolidate
        self.tol = tol
        self.consolidation_steps = consolidation_steps
        self.servo_cap = servo_cap
        self.lateral_rate_cap = float(lateral_rate_cap)
        self.damping_reference = bool(damping_reference)
        self.ramp_steps = int(ramp_steps)
        self.quasi_static_I = quasi_static_I
        sp = sample.specimen
        self.platens = sp.axial_walls
        self.laterals = sp.lateral_walls
        self.lengths0 = sp.lengths()
        self._last = None     # (time, axial length, lateral length) of the last row

    # ------------------------------------------------------------------ phases
    def phases(self) -> list[Phase]:
        out = []
        if self.do_consolidate:
            out.append(consolidation_phase(self.sigma3, tol=self.tol,
                                           max_steps=self.consolidation_steps))
        out.append(Phase("shear", enter=self._start_shear, each=self._ramp, done=self._shear_done,
                         leave=self._end_shear, info={"sigma3": self.sigma3, "strain_rate": self.strain_rate}))
        return out

    def _platen_speed(self) -> float:
        """Speed of each platen: half the axial strain rate times the initial
        height, reached linearly over ``ramp_steps`` (no impulsive start)."""
        full = 0.5 * self.strain_rate * self.specimen.axial_length(self.lengths0)
        if self.ramp_steps <= 0:
            return full
        return full * min(1.0, (self.steps_in_phase + 0.5 * self.check_every) / self.ramp_steps)

    def _start_shear(self, test):
        sp, servo = self.specimen, self.servo
        self.lengths0 = sp.lengths()
        self._last = None
        lengths = sp.lengths()
        for k in self.laterals:
            cap = self.servo_cap
            if cap is None:   # the quasi-static speed, or faster for a quick test
                cap = max(servo.speed_for_strain_rate(
                              k, self.lateral_rate_cap * self.strain_rate, lengths),
                          servo.quasi_static_speed(k, lengths))
            servo.control(k, self.sigma3, cap=cap)
        speed = self._platen_speed()
        for k in self.platens:
            servo.release(k, velocity=speed * sp.direction(k))   # inwards: compression
        self.state.update(peak=-math.inf, eps1_peak=0.0, bounds=None, shear_phase=self.phase_index,
                          checks=[])   # checks: (step, eps1, stress ratio, sigma3)

    def _ramp(self, test):
        if self.damping_reference:
            self._follow_deformation()
        if self.steps_in_phase <= self.ramp_steps + self.check_every:
            speed = self._platen_speed()
            for k in self.platens:
                self.world.set_wall_velocity(k, speed * self.specimen.direction(k))

    def _follow_deformation(self):
        """Local damping on the velocity relative to the walls' affine field
        (``World.set_damping_reference``): the strain rate of each axis since the
        last check, about the specimen's centre.  On the absolute velocity the
        damping drags the particles against the deformation; measured on a
        400-disk biaxial sample at I = 1e-3 (alpha = 0.7) that body force made the
        platens' stress 4.6 % above the contacts' Love-Weber stress and the side
        lines' 5 % below it, a bias that grows with the sample's size."""
        lo, hi = self.specimen.bounds()
        t = self.world.time
        last, self.state["bounds"] = self.state.get("bounds"), (t, lo, hi)
        if last is not None and t > last[0]:
            rate = np.log((hi - lo) / (last[2] - last[1])) / (t - last[0])
            self.world.set_damping_reference(np.diag(rate), 0.5 * (lo + hi))

    def _end_shear(self, test):
        if self.damping_reference:
            self.world.set_damping_reference(None)

    def _shear_done(self, test) -> bool:
        # cheap reads only (wall forces and positions); the history row is separate
        sp, servo = self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        s3 = servo.stress(self.laterals, forces, areas)
        ratio = servo.stress(self.platens, forces, areas) / s3 if s3 > 0 else math.nan
        eps1 = float(M.engineering_strain(sp.axial_length(lengths), sp.axial_length(self.lengths0)))
        if ratio > self.state["peak"]:
            self.state["peak"], self.state["eps1_peak"] = ratio, eps1
        self.state["checks"].append((self.world.step_count, eps1, ratio, s3))
        if eps1 >= self.max_strain:
            return True
        if self.post_peak_strain is not None and \
                eps1 - self.state["eps1_peak"] >= self.post_peak_strain:
            return True
        return self.peak_drop is not None and ratio < (1.0 - self.peak_drop) * self.state["peak"]

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        w, sp, servo = self.world, self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        L1 = sp.axial_length(lengths)
        L3 = sp.lateral_lengths(lengths)
        s1 = servo.stress(self.platens, forces, areas)
        s3 = servo.stress(self.laterals, forces, areas)
        volume = sp.volume(lengths)
        st = M.packing_state(w, volume)
        rate = self._strain_rate(w.time, L1, float(np.mean(L3)))
        p = M.mean_stress(s1, s3, w.dim)
        d_mean, density = M.grain_scales(w)     # clumps: equivalent diameters, their volumes
        axis = sp.axial_axis
        lw = st["love_weber"]
        lateral_axes = [a for a in range(w.dim) if a != axis]
        row = {"eps1": float(M.engineering_strain(L1, sp.axial_length(self.lengths0))),
               "eps1_mid": float(M.midpoint_strain(L1, sp.axial_length(self.lengths0))),
               "eps3": float(np.mean(M.engineering_strain(L3, sp.lateral_lengths(self.lengths0)))),
               "eps_v": M.volumetric_strain(volume, sp.volume(self.lengths0)),
               "sigma1": s1, "sigma3": s3, "q": s1 - s3, "p": p,
               "stress_ratio": s1 / s3 if s3 > 0 else math.nan,
               "lw_sigma1": float(lw[axis, axis]),
               "lw_sigma3": float(np.mean([lw[a, a] for a in lateral_axes])),
               "CN": st["CN"], "CN_eff": st["CN_eff"], "porosity": st["porosity"],
               "porosity_eff": st["porosity_eff"], "void_ratio": st["void_ratio"],
               "fabric_anisotropy": st["fabric_anisotropy"],
               "I": M.inertial_number(rate, d_mean, density, p)}
        stresses = servo.stresses(forces, areas)
        for name, k in sp.walls.items():
            row[f"sigma_{name}"] = float(stresses[k])
        return row

    def _strain_rate(self, t: float, L1: float, L3: float) -> float:
        """Largest of the axial and lateral strain rates since the last row."""
        last, self._last = self._last, (t, L1, L3)
        if last is None or t <= last[0]:
            return self.strain_rate if self.phase is not None and self.phase.name == "shear" else 0.0
        dt = t - last[0]
        return max(abs(L1 - last[1]) / (dt * L1), abs(L3 - last[2]) / (dt * L3))

    # ------------------------------------------------------------------ results
    def summary(self) -> dict:
        """Peak stress ratio and servo accuracy from the checks (every
        ``check_every`` steps of shearing), Love-Weber against the walls from the
        history rows with I < ``quasi_static_I``."""
        checks = np.array(self.state.get("checks", []), float).reshape(-1, 4)
        if not len(checks):
            return {}
        ratio = checks[:, 2]
        ipk = int(np.nanargmax(ratio))
        dev = np.abs(checks[:, 3] - self.sigma3) / self.sigma3
        index = self.state.get("shear_phase")
        rows = [row for row in self.rows if row["phase"] == index and row["I"] < self.quasi_static_I]
        lw = np.array([[abs(row["lw_sigma1"] - row["sigma1"]) / row["sigma1"],
                        abs(row["lw_sigma3"] - row["sigma3"]) / row["sigma3"]] for row in rows])
        to_peak = [i for i, row in enumerate(rows) if row["step"] <= checks[ipk, 0]]
        return {"peak_stress_ratio": float(ratio[ipk]), "eps1_at_peak": float(checks[ipk, 1]),
                "step_at_peak": int(checks[ipk, 0]),
                "sigma3_deviation_mean": float(dev.mean()), "sigma3_deviation_max": float(dev.max()),
                "sigma3_deviation_mean_to_peak": float(dev[: ipk + 1].mean()),
                "sigma3_deviation_max_to_peak": float(dev[: ipk + 1].max()),
                "love_weber_error_max": float(lw.max()) if len(lw) else math.nan,
                "love_weber_error_max_to_peak": float(lw[to_peak].max()) if to_peak else math.nan,
                "quasi_static_rows": len(rows), "checks": len(checks)}


class Biaxial(AxialCompression):
    """Biaxial test (2D): four walls (lines), the lateral pair servoed to
    sigma3, the platens strain-controlled.  Sample: a 2D
    :func:`tidem.generate.prep.box_sample` (platens: the y walls by default).

    >>> t = Biaxial(sample, sigma3=100e3, strain_rate=0.01, max_strain=0.1)
    >>> h = t.run("out/biaxial")
    """

    name = "biaxial"

    def __init__(self, sample, sigma3: float, strain_rate: float, **options):
        if sample.world.dim != 2 or sample.specimen.kind != "box":
            raise ValueError("biaxial: needs a 2D box sample (tidem.generate.prep.box_sample)")
        super().__init__(sample, sigma3, strain_rate, **options)
