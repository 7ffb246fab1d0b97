"""Cyclic triaxial loading (seed 003 §2.4, Table 2): after isotropic consolidation
at the confining pressure P, the deviator q cycles N times between q_min and q_max,
stress-controlled, the lateral wall(s) servoed to P.

Seed 003 §2.4: "the specimen is first isotropically compressed to the expected
confining pressure by servo control.  Then, the specimen is compressed to the
corresponding stress level and unloaded at the prescribed amplitude of cyclic
loading before the next round of loading" (P = 0.5-2 MPa, S_L = 0.25-0.9,
U_a = 0.25-1, N = 50).  Fig. 1 measures both against the peak deviator
(sigma1 - sigma3)_t of a monotonic test at the same pressure:

* the stress level S_L sets the top of the cycles, q_max = S_L q_peak;
* the amplitude U_a is the fraction of q_max taken off when unloading,
  q_min = (1 - U_a) q_max (U_a = 1 unloads to the isotropic state q = 0; a fraction
  of q_peak instead would make S_L = 0.25 with U_a = 1 unload below q = 0, and
  Table 2 combines them).

q_peak is given, or measured by a monotonic :class:`~tidem.lab.triaxial.Triaxial`
on a copy of the consolidated sample (the sample is saved, sheared to its peak and
restored: one World, no second compilation).

The axial load is stress-controlled: the top platen is servoed (seed 001 eq. 9-14)
to sigma1 = P + q_target, the bottom platen stays, and q_target follows the
programme: it ramps linearly to the next reversal over ``half_cycle_steps`` steps
(0: it jumps, and the servo's speed cap, seed 003's inertial number, sets the
pace), and the load reverses once both platens hold the reversal stress within
``tol`` for ``hold_checks`` checks (the sample in axial equilibrium).  Cycle N is a loading from q_min (q = 0 for
the first) to q_max and the unloading back (seed 003 Fig. 7a: A, C, D); the
reversal at the end of an unloading is recorded as the first row of the next
cycle, so each cycle's span (:func:`tidem.calibrate.fits.cyclic_measures`) ends
on it.

History: the triaxial columns (:mod:`tidem.lab.triaxial`: ``eps1``, ``eps_v``,
``sigma1``, ``sigma3``, ``q``, ``p``, ``CN``, ``CN_eff``, ``porosity``,
``porosity_eff`` ...; strains from the start of cycling) plus ``cycle``
(integer, non-decreasing; 0 before cycling) and ``q_target``.
"""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .protocol import Phase, ProtocolError, consolidation_phase
from .triaxial import Triaxial

DEFAULT_REFERENCE_I = 1e-4     # quasi-static: seed 003 asks for I << 1e-3


def cycle_stresses(q_peak: float, stress_level: float, amplitude: float) -> tuple[float, float]:
    """(q_min, q_max) of seed 003's programme: q_max = S_L q_peak,
    q_min = (1 - U_a) q_max."""
    if not q_peak > 0:
        raise ValueError(f"cyclic: q_peak must be > 0, got {q_peak}")
    if not 0 < stress_level <= 1:
        raise ValueError(f"cyclic: stress level S_L must be in (0, 1], got {stress_level}")
    if not 0 < amplitude <= 1:
        raise ValueError(f"cyclic: amplitude U_a must be in (0, 1], got {amplitude}")
    q_max = stress_level * q_peak
    return (1.0 - amplitude) * q_max, q_max


class Cyclic(Triaxial):
    """Cyclic triaxial test on a 3D cylinder or box sample.

    >>> t = Cyclic(sample, pressure=1.0e6, stress_level=0.7, amplitude=0.5, cycles=50)
    >>> h = t.run("out/cyclic")   # history.csv, summary.json, hysteresis.png, plastic_strain.png
    >>> s = t.summary(); s["plastic_accumulated"], s["eq8"], s["resilient_modulus"]

    ``q_peak``: the monotonic peak deviator at ``pressure`` (None: measured on a copy
    by a Triaxial at ``reference_strain_rate``, default the rate of inertial number
    1e-4, with ``reference`` passed on to it, e.g. ``{"post_peak_strain": 0.02}``).
    ``q_min``/``q_max`` override the S_L/U_a programme.  ``max_strain``: the test
    stops (failed) if the axial strain passes it (q_max above what the sample carries).
    ``damping_reference``: while cycling, local damping acts on the velocity relative
    to the walls' affine field, as in the monotonic tests (False: on the absolute
    velocity, whose drag held the bottom platen up to 11 % of q_max below the top).
    """

    name = "cyclic"

    def __init__(self, sample, pressure: float, stress_level: float = 0.7,
                 amplitude: float = 0.5, cycles: int = 50, q_peak: float | None = None,
                 q_min: float | None = None, q_max: float | None = None,
                 half_cycle_steps: int = 0, tol: float = 0.005, hold_checks: int = 2,
                 half_cycle_limit: int = 200_000, max_strain: float = 0.2,
                 reference_strain_rate: float | None = None, reference: dict | None = None,
                 membrane_stiffness: float | None = None, consolidate: bool = True,
                 consolidation_steps: int = 200_000, history_every: int = 200,
                 check_every: int = 50, snapshot_every: int | None = None,
                 snapshot_field: str = "speed", servo_cap: float | None = None,
                 plot: bool = True, damping_reference: bool = True):
        if not pressure > 0:
            raise ValueError(f"cyclic: pressure must be > 0, got {pressure}")
        if not (isinstance(cycles, (int, np.integer)) and cycles >= 1):
            raise ValueError(f"cyclic: cycles must be a whole number >= 1, got {cycles}")
        if not (isinstance(half_cycle_steps, (int, np.integer)) and half_cycle_steps >= 0):
            raise ValueError(f"cyclic: half_cycle_steps must be a whole number >= 0, "
                             f"got {half_cycle_steps}")
        if not (isinstance(hold_checks, (int, np.integer)) and hold_checks >= 1):
            raise ValueError(f"cyclic: hold_checks must be a whole number >= 1, got {hold_checks}")
        if q_peak is not None and not q_peak > 0:
            raise ValueError(f"cyclic: q_peak must be > 0, got {q_peak}")
        if (q_min is None) != (q_max is None):
            raise ValueError("cyclic: give both q_min and q_max, or neither")
        if q_max is not None and not 0 <= q_min < q_max:
            raise ValueError(f"cyclic: needs 0 <= q_min < q_max, got {q_min}, {q_max}")
        cycle_stresses(1.0, stress_level, amplitude)       # checks S_L and U_a
        w = sample.world
        rate = reference_strain_rate or _quasi_static_rate(w, pressure, DEFAULT_REFERENCE_I)
        super().__init__(sample, sigma3=pressure, strain_rate=rate, max_strain=max_strain,
                         membrane_stiffness=membrane_stiffness, consolidate=consolidate,
                         tol=tol, consolidation_steps=consolidation_steps,
                         history_every=history_every, check_every=check_every,
                         snapshot_every=snapshot_every, snapshot_field=snapshot_field,
                         servo_cap=servo_cap, plot=plot, damping_reference=damping_reference)
        self.pressure = float(pressure)
        self.stress_level = float(stress_level)
        self.amplitude = float(amplitude)
        self.cycles = int(cycles)
        self.q_peak = None if q_peak is None else float(q_peak)
        self.q_range = None if q_max is None else (float(q_min), float(q_max))
        self.half_cycle_steps = int(half_cycle_steps)
        self.hold_checks = int(hold_checks)
        self.half_cycle_limit = int(half_cycle_limit)
        self.reference = dict(reference or {})
        self.reference_test: Triaxial | None = None
        self.bottom, self.top = sample.specimen.axial_walls

    # ------------------------------------------------------------------ phases
    def phases(self):
        if self.do_consolidate:
            yield consolidation_phase(self.pressure, tol=self.tol,
                                      max_steps=self.consolidation_steps)
        yield Phase("cyclic", enter=self._start_cycling, each=self._drive, done=self._cycling_done,
                    leave=self._end_shear,
                    info={"pressure": self.pressure, "stress_level": self.stress_level,
                          "amplitude": self.amplitude, "cycles": self.cycles})

    def measure_q_peak(self) -> float:
        """The monotonic peak deviator at the confining pressure: a Triaxial on the
        consolidated sample, which is then restored (seed 003 Fig. 1: (sigma1 - sigma3)_t)."""
        sample = self.sample
        saved = sample.save()
        options = {"max_strain": 0.15, "post_peak_strain": 0.02, "plot": self.make_plot,
                   "history_every": self.history_every, "check_every": self.check_every}
        options.update(self.reference)
        test = Triaxial(sample, sigma3=self.pressure, strain_rate=self.strain_rate,
                        consolidate=False, servo_cap=self.servo_cap, **options)
        try:
            test.run(None if self.out is None else self.out / "reference")
        finally:
            sample.restore(saved)
            # the wall force sums the servo reads are those of the last step run: one
            # step from the restored state makes them this state's again
            self.world.run(steps=1)
        self.reference_test = test
        return float(test.summary()["q_peak"])

    def _start_cycling(self, test):
        if self.q_range is None:
            if self.q_peak is None:
                self.q_peak = self.measure_q_peak()
            self.q_range = cycle_stresses(self.q_peak, self.stress_level, self.amplitude)
        sp, servo = self.specimen, self.servo
        self.lengths0 = sp.lengths()
        self._last = None
        servo.control(self.laterals, self.pressure, cap=self.servo_cap)
        servo.release(self.bottom)
        servo.control(self.top, self.pressure, cap=self.servo_cap)
        self.state.update(cycle=1, loading=True, q_from=0.0, q_to=self.q_range[1], q_target=0.0,
                          half_start=self.world.step_count, within=0, failed=False, completed=0,
                          cyclic_phase=self.phase_index, reversals=[], bounds=None)
        self.record()           # A of the first cycle: q = 0, eps1 = 0

    def _drive(self, test):
        """Move q_target along the ramp and send it to the top platen's servo; damp
        relative to the walls' affine field, as the monotonic tests do."""
        st = self.state
        if self.damping_reference:
            self._follow_deformation()
        if self.half_cycle_steps > 0:
            f = min(1.0, (self.world.step_count - st["half_start"]) / self.half_cycle_steps)
        else:
            f = 1.0
        st["q_target"] = st["q_from"] + f * (st["q_to"] - st["q_from"])
        self.servo.set_target(self.top, self.pressure + st["q_target"])

    def _cycling_done(self, test) -> bool:
        st = self.state
        sp, servo = self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        sigma_top = servo.stress(self.top, forces, areas)
        sigma_bottom = servo.stress(self.bottom, forces, areas)
        eps1 = float(M.engineering_strain(sp.axial_length(lengths), sp.axial_length(self.lengths0)))
        if eps1 >= self.max_strain:
            st.update(failed=True, why=f"axial strain reached max_strain = {self.max_strain} "
                                       f"in cycle {st['cycle']}: q_max is above the strength")
            return True
        if self.world.step_count - st["half_start"] > self.half_cycle_limit:
            raise ProtocolError(f"cyclic: cycle {st['cycle']} did not reach q = {st['q_to']:.4g} "
                                f"Pa in {self.half_cycle_limit} steps")
        target = self.pressure + st["q_to"]
        on_ramp_end = st["q_target"] == st["q_to"]
        # both platens: the servoed top reaches the target first and the bottom only once
        # the sample is in axial equilibrium (measured: 9-12 % of q_max lower when the load
        # reversed on the top alone); q and seed 003's programme are that equilibrium's
        ok = on_ramp_end and all(abs(s - target) <= self.tol * target for s in (sigma_top, sigma_bottom))
        st["within"] = st["within"] + 1 if ok else 0
        if st["within"] < self.hold_checks:
            return False
        return self._reverse()

    def _reverse(self) -> bool:
        """At q_max: unload.  At q_min: the cycle ends; the next one starts (its first
        row is this reversal) unless that was the last."""
        st = self.state
        q_min, q_max = self.q_range
        st["reversals"].append((self.world.step_count, st["cycle"], st["q_to"]))
        if st["loading"]:
            self.record()                      # C: the peak of this cycle
            st.update(loading=False, q_from=q_max, q_to=q_min)
        else:
            st["completed"] = st["cycle"]
            if st["cycle"] >= self.cycles:
                return True                    # the phase's end records D
            st["cycle"] += 1
            self.record()                      # D of the last cycle = A of this one
            st.update(loading=True, q_from=q_min, q_to=q_max)
        st.update(half_start=self.world.step_count, within=0)
        self._drive(self)                      # the new target at once
        return False

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        row = super().measure()
        in_cycling = self.state.get("cyclic_phase") == self.phase_index
        row["cycle"] = int(self.state.get("cycle", 0)) if in_cycling else 0
        row["q_target"] = float(self.state.get("q_target", math.nan)) if in_cycling else math.nan
        return row

    # ------------------------------------------------------------------ results
    def cycle_table(self):
        """Per-cycle measures of the axial strain and of the volumetric strain
        (:func:`tidem.calibrate.fits.cyclic_measures`), from the cycling rows."""
        from ..calibrate import fits

        h = self.history()
        cycle = h["cycle"]
        completed = self.state.get("completed", 0)
        if completed < 1:
            raise ValueError("cyclic: no cycle was completed")
        # the complete cycles, up to the first row after them (the last one's end D)
        start = int(np.argmax(cycle > 0))
        beyond = np.nonzero(cycle > completed)[0]
        on = slice(start, int(beyond[0]) + 1 if beyond.size else cycle.size)
        axial = fits.cyclic_measures(h["eps1"][on], h["q"][on], cycle[on])
        volumetric = fits.cyclic_measures(h["eps_v"][on], h["q"][on], cycle[on])
        return axial, volumetric

    def summary(self) -> dict:
        """q_peak, q_min, q_max; per cycle the plastic (eps_D - eps_A) and resilient
        (eps_C - eps_D) axial and volumetric strains, the resilient modulus
        (q_C - q_D) / (eps_C - eps_D) and the loop area; the seed 003 eq. 8 fits of the
        accumulated plastic strains against N with their R^2."""
        from ..calibrate import fits

        out = {"pressure": self.pressure, "stress_level": self.stress_level,
               "amplitude": self.amplitude, "q_peak": self.q_peak,
               "q_min": None if self.q_range is None else self.q_range[0],
               "q_max": None if self.q_range is None else self.q_range[1],
               "failed": bool(self.state.get("failed", False))}
        if out["failed"]:
            out["failure"] = self.state.get("why", "")
        if self.reference_test is not None:
            ref = self.reference_test.summary()
            out["reference"] = {k: ref.get(k) for k in ("q_peak", "eps1_at_q_peak", "phi_peak_deg",
                                                        "E50", "sigma3_mean")}
        if not self.rows or "cyclic_phase" not in self.state:
            return out
        try:
            axial, volumetric = self.cycle_table()
        except ValueError as err:
            out["cycles_error"] = str(err)
            return out
        out["cycles_completed"] = int(axial.n.size)
        for key in ("n", "plastic", "plastic_accumulated", "resilient", "resilient_modulus",
                    "loop_area", "work"):
            out[key] = getattr(axial, key).tolist()
        for name, key in (("plastic_v", "plastic"), ("resilient_v", "resilient"),
                          ("plastic_v_accumulated", "plastic_accumulated")):
            out[name] = getattr(volumetric, key).tolist()
        later = axial.resilient_modulus[1:] if axial.n.size > 1 else axial.resilient_modulus
        out["E_ur"] = float(np.nanmean(later))    # seed 003 eq. 13-14 (the first loading aside)
        for key, eps in (("eq8", axial.plastic_accumulated),
                         ("eq8_v", volumetric.plastic_accumulated)):
            try:
                fit = fits.fit_plastic_strain_law(axial.n, eps)
            except ValueError as err:
                out[f"{key}_error"] = str(err)
                continue
            out[key] = {**fit.params, "r2": fit.r2}
        return out

    # ------------------------------------------------------------------ output
    def plot(self, out_dir):
        """``hysteresis.png`` (q - eps1 loops by cycle) and ``plastic_strain.png``
        (accumulated plastic axial strain against N with the eq. 8 fit)."""
        from pathlib import Path

        from .. import io as tio

        out = Path(out_dir)
        h = self.history()
        if not np.any(h["cycle"] > 0):
            return
        tio.plot_hysteresis(out / "hysteresis.png", h["eps1"], h["q"], h["cycle"],
                            title=f"{self.name}: P = {self.pressure / 1e3:.4g} kPa, "
                                  f"S_L = {self.stress_level:g}, U_a = {self.amplitude:g}")
        s = self.summary()
        if "plastic_accumulated" not in s:
            return
        fit = None
        if "eq8" in s:
            p = s["eq8"]
            from ..calibrate.fits import plastic_strain_law

            n_fit = np.linspace(0.0, max(s["n"]), 200)
            fit = (n_fit, plastic_strain_law(n_fit, p["alpha"], p["beta"], p["gamma"]))
        tio.plot_plastic_strain(out / "plastic_strain.png", s["n"], s["plastic_accumulated"],
                                fit=fit, fit_label=f"eq. 8 fit, R^2 = {s['eq8']['r2']:.4f}"
                                if "eq8" in s else "eq. 8 fit")


def _quasi_static_rate(world, pressure: float, inertial: float) -> float:
    """Strain rate of inertial number ``inertial`` at ``pressure`` (seed 003:
    I = rate * d * sqrt(rho / p))."""
    r = world.radii
    density = float(np.sum(world.masses) / M.particle_volume(r, world.dim).sum())
    return inertial * math.sqrt(pressure / density) / (2.0 * float(np.mean(r)))
