"""Oedometer (confined compression): a rigid ring, the top platen stress-controlled
through a loading programme (load, unload, reload), the bottom platen fixed.

Seed 002 §3: "The top and the bottom walls simulate loading platens and the
lateral ones simulate the confining ring"; the sample is loaded, unloaded and
reloaded "past the point of maximum vertical stress achieved in the virgin
compression", and read as void ratio against the vertical stress, with the
stiffness modulus ``Es = d sigma_v / d eps`` (120 MN/m2 between 500 and 1000 kPa).
Seed 002 drives the platens at a constant velocity; here, as in the standard
incremental test ("increments of load until a desired stress level is reached"),
each stage of ``stages`` (vertical stresses [Pa]) is applied by the servo of the
top platen (seed 001 eq. 9-14) and held until the sample has settled: the platen stress within ``tol`` of the stage's and
the axial strain rate so small that its inertial number (seed 003 §2.3,
I = strain rate * d * sqrt(rho / p)) is below ``settle_I``, for ``hold_checks``
checks in a row (the creep criterion); or until ``stage_steps`` steps.

The ring is the cylinder's lateral wall (a :class:`~tidem.lab.specimen.CylinderSpecimen`,
the usual oedometer) or the side walls of a box (seed 002's cubic sample; in 2D
two side lines), held in place; its walls measure the lateral stress.

History columns (compression positive): ``stage`` (1, 2, ... ; the programme's
stage), ``sigma_target``, ``sigma_v`` (top platen, seed 001 eq. 4-5),
``sigma_bottom``, ``sigma_h`` (ring: summed force over summed area), ``K0 =
sigma_h / sigma_v``, ``eps_v`` (= the axial strain (H0 - H) / H0: the ring keeps
the cross-section), ``void_ratio``, ``porosity``, ``porosity_eff``, ``CN``,
``CN_eff``, ``lw_sigma_v``, ``lw_sigma_h`` (Love-Weber stress of the particles),
``I`` (inertial number of the axial strain rate), one stress column per wall.
"""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .protocol import LabTest, Phase

DEFAULT_STAGES = (100e3, 200e3, 400e3, 800e3, 400e3, 100e3, 400e3, 1600e3)
DEFAULT_SETTLE_I = 1e-5     # 100 times below seed 003's quasi-static bound 1e-3
SNAP = 0.01                 # an Es stress within 1 % of a branch's end counts as on it


class Oedometer(LabTest):
    """Incremental oedometer test on a prepared sample (:mod:`tidem.generate.prep`).

    >>> t = Oedometer(sample, stages=[100e3, 200e3, 400e3, 800e3, 400e3, 100e3, 400e3, 1600e3])
    >>> h = t.run("out/oedometer")     # history arrays; history.csv, summary.json, oedometer.png
    >>> s = t.summary(); s["Es"], s["Es_unload"], s["Cc"], s["Cs"], s["K0"]
    """

    name = "oedometer"

    def __init__(self, sample, stages=DEFAULT_STAGES, tol: float = 0.005,
                 settle_I: float = DEFAULT_SETTLE_I, hold_checks: int = 3,
                 stage_steps: int = 200_000, on_limit: str = "next",
                 es_range: tuple[float, float] | None = None, save_states: bool = False,
                 history_every: int = 200, check_every: int = 50,
                 snapshot_every: int | None = None, snapshot_field: str = "speed",
                 servo_cap: float | None = None, plot: bool = True):
        super().__init__(sample, history_every=history_every, snapshot_every=snapshot_every,
                         check_every=check_every, snapshot_field=snapshot_field)
        sp = sample.specimen
        if sp.kind == "box" and sp.axial_axis != sp.dim - 1:
            raise ValueError("oedometer: the box's axial axis must be its last (the platens "
                             "are its top and bottom walls)")
        stages = [float(s) for s in np.atleast_1d(np.asarray(stages, float))]
        if not stages or not all(s > 0 for s in stages):
            raise ValueError(f"oedometer: stages must be vertical stresses > 0 [Pa], got {stages}")
        if not 0 < tol < 1:
            raise ValueError(f"oedometer: tol must be in (0, 1), got {tol}")
        if not settle_I > 0:
            raise ValueError(f"oedometer: settle_I must be > 0, got {settle_I}")
        if not (isinstance(hold_checks, (int, np.integer)) and hold_checks >= 1):
            raise ValueError(f"oedometer: hold_checks must be a whole number >= 1, "
                             f"got {hold_checks}")
        if not stage_steps >= 1:
            raise ValueError(f"oedometer: stage_steps must be >= 1, got {stage_steps}")
        if es_range is not None and not (len(es_range) == 2 and 0 < es_range[0] < es_range[1]):
            raise ValueError(f"oedometer: es_range must be (sigma_a, sigma_b) with 0 < a < b, "
                             f"got {es_range}")
        self.stages = stages
        self.tol = float(tol)
        self.settle_I = float(settle_I)
        self.hold_checks = int(hold_checks)
        self.stage_steps = int(stage_steps)
        self.on_limit = on_limit
        self.es_range = None if es_range is None else (float(es_range[0]), float(es_range[1]))
        self.save_states = save_states
        self.servo_cap = servo_cap
        self.make_plot = plot
        self.bottom, self.top = sp.axial_walls
        self.ring = list(sp.lateral_walls)
        self.height0 = sp.axial_length()
        self.stage_phases: dict[int, int] = {}    # phase index -> stage number (1, 2, ...)
        self.stage_states: list[dict] = []        # Sample.save() at each stage end (save_states)
        r = self.world.radii
        self._d_mean = 2.0 * float(np.mean(r))
        self._density = float(np.sum(self.world.masses) / np.sum(M.particle_volume(r, sp.dim)))
        self._last = None                          # (time, height) of the last history row

    # ------------------------------------------------------------------ phases
    def phases(self) -> list[Phase]:
        return [Phase(f"stage{k + 1}", enter=self._enter_stage(k), done=self._settled,
                      max_steps=self.stage_steps, on_limit=self.on_limit, leave=self._leave_stage,
                      info={"sigma_v": sigma, "why": self._why})
                for k, sigma in enumerate(self.stages)]

    def _enter_stage(self, k: int):
        def enter(test):
            servo = self.servo
            if k == 0:
                # the ring and the bottom platen become rigid and fixed; strains from here
                for wall in {self.bottom, *self.ring, *servo.controlled} - {self.top}:
                    servo.release(wall)
                self.height0 = self.specimen.axial_length()
                self._last = None
            servo.control(self.top, self.stages[k], cap=self.servo_cap)
            self.stage_phases[self.phase_index] = k + 1
            self.state.update(stage=k + 1, within=0, check=None, deviation=math.nan,
                              settle_I=math.nan)
        return enter

    def _settled(self, test) -> bool:
        """The creep criterion: stress on target and the platen (nearly) at rest."""
        sp, servo = self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        target = self.stages[self.state["stage"] - 1]
        sigma_v = servo.stress(self.top, forces, areas)
        height = sp.axial_length(lengths)
        now = (self.world.time, height)
        last, self.state["check"] = self.state["check"], now
        if last is None or now[0] <= last[0]:
            return False
        rate = abs(height - last[1]) / ((now[0] - last[0]) * height)
        p = M.mean_stress(sigma_v, servo.stress(self.ring, forces, areas), sp.dim)
        inertial = M.inertial_number(rate, self._d_mean, self._density, p)
        deviation = abs(sigma_v - target) / target
        self.state.update(deviation=deviation, settle_I=inertial)
        ok = deviation < self.tol and inertial < self.settle_I
        self.state["within"] = self.state["within"] + 1 if ok else 0
        return self.state["within"] >= self.hold_checks

    def _leave_stage(self, test):
        if self.save_states:
            self.stage_states.append(self.sample.save())

    def _why(self, test) -> str:
        return (f"stress deviation {self.state.get('deviation', math.nan):.3g} (tol {self.tol}), "
                f"inertial number {self.state.get('settle_I', math.nan):.3g} "
                f"(settle_I {self.settle_I})")

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        w, sp, servo = self.world, self.specimen, self.servo
        lengths = sp.lengths()
        areas = sp.areas(lengths)
        forces = servo.forces()
        height = sp.axial_length(lengths)
        sigma_v = servo.stress(self.top, forces, areas)
        sigma_h = servo.stress(self.ring, forces, areas)
        st = M.packing_state(w, sp.volume(lengths))
        lw = st["love_weber"]
        ax = sp.axial_axis
        lateral = [a for a in range(sp.dim) if a != ax]
        p = M.mean_stress(sigma_v, sigma_h, sp.dim)
        stage = self.state.get("stage", 0)
        row = {"stage": stage, "sigma_target": self.stages[stage - 1] if stage else math.nan,
               "sigma_v": sigma_v, "sigma_bottom": servo.stress(self.bottom, forces, areas),
               "sigma_h": sigma_h, "K0": sigma_h / sigma_v if sigma_v > 0 else math.nan,
               "eps_v": float(M.engineering_strain(height, self.height0)),
               "void_ratio": st["void_ratio"], "porosity": st["porosity"],
               "porosity_eff": st["porosity_eff"], "CN": st["CN"], "CN_eff": st["CN_eff"],
               "lw_sigma_v": float(lw[ax, ax]),
               "lw_sigma_h": float(np.mean([lw[a, a] for a in lateral])),
               "I": M.inertial_number(self._strain_rate(w.time, height), self._d_mean,
                                      self._density, p)}
        stresses = servo.stresses(forces, areas)
        for name, k in sp.walls.items():
            row[f"sigma_{name}"] = float(stresses[k])
        return row

    def _strain_rate(self, t: float, height: float) -> float:
        last, self._last = self._last, (t, height)
        if last is None or t <= last[0]:
            return 0.0
        return abs(height - last[1]) / ((t - last[0]) * height)

    # ------------------------------------------------------------------ results
    def stage_ends(self) -> dict:
        """The settled state at the end of every stage (its last history row):
        arrays ``stage``, ``sigma_target``, ``sigma_v``, ``sigma_h``, ``K0``,
        ``eps_v``, ``void_ratio``, ``porosity``, ``CN``, ``CN_eff``, ``step``, and
        ``settled`` (the creep criterion held, not the step limit)."""
        last = {}
        for row in self.rows:
            if row["phase"] in self.stage_phases:
                last[row["phase"]] = row
        keys = ("stage", "sigma_target", "sigma_v", "sigma_h", "K0", "eps_v", "void_ratio",
                "porosity", "CN", "CN_eff", "step")
        rows = [last[p] for p in sorted(last)]
        out = {key: np.array([row[key] for row in rows], float) for key in keys}
        out["settled"] = np.array([p < len(self.phase_log) and self.phase_log[p]["ended"] == "done"
                                   for p in sorted(last)], bool)
        return out

    def summary(self) -> dict:
        """Stage ends, e-log sigma_v branches, Es (seed 002: Es = d sigma_v / d eps
        between two stresses) on the first loading, unloading and reloading branches,
        Es of every load increment, Cc and Cs, K0 on first loading."""
        from ..calibrate import fits

        ends = self.stage_ends()
        sv, ev, e = ends["sigma_v"], ends["eps_v"], ends["void_ratio"]
        out = {"stages": {k: v.tolist() for k, v in ends.items()}}
        if sv.size < 2:
            return out
        branches = fits.split_branches(sv)
        out["branches"] = [tuple(b) for b in branches]
        dsv, dev = np.diff(sv), np.diff(ev)
        with np.errstate(divide="ignore", invalid="ignore"):
            out["Es_increments"] = np.where(dev != 0, dsv / dev, math.nan).tolist()
        out["all_settled"] = bool(np.all(ends["settled"]))
        first = {kind: next((br for br in branches if br.kind == kind), None)
                 for kind in ("loading", "unloading", "reloading")}
        loading, unloading = first["loading"], first["unloading"]
        if loading is None:          # a programme that starts by unloading
            return out
        a, b = self._es_pair(ends, loading)
        out["es_range"] = [a, b]
        for kind, branch in first.items():
            key = "Es" if kind == "loading" else f"Es_{kind[:-3]}"
            out[key] = self._branch_modulus(sv, ev, branch, a, b, kind == "reloading")
        for key, branch in (("Cc", loading), ("Cs", unloading)):
            if branch is not None:   # seed 002 Fig. 6: e against log sigma_v
                part = slice(branch.start, branch.stop)
                fit = fits.compression_index(sv[part], e[part])
                out[key], out[f"{key}_r2"] = fit["index"], fit.r2
        out["K0_loading"] = ends["K0"][loading.start:loading.stop].tolist()
        out["K0"] = float(ends["K0"][loading.stop - 1])
        if unloading is not None:
            out["K0_unloaded"] = float(ends["K0"][unloading.stop - 1])
        return out

    def _es_pair(self, ends: dict, loading) -> tuple[float, float]:
        """``es_range``, or the last two stage stresses of the first loading."""
        if self.es_range is not None:
            return self.es_range
        targets = ends["sigma_target"][loading.start:loading.stop]
        return float(targets[-2]), float(targets[-1])

    @staticmethod
    def _branch_modulus(sv, ev, branch, a: float, b: float, reloading: bool = False) -> float:
        """Secant Es between a and b on a branch (stresses sorted upwards; a
        reloading branch only up to the previous maximum stress, beyond which it is
        virgin loading again); NaN where the branch does not span them."""
        from ..calibrate import fits

        if branch is None:
            return math.nan
        s, eps = sv[branch.start:branch.stop], ev[branch.start:branch.stop]
        if reloading:
            keep = s <= sv[: branch.start + 1].max() * (1.0 + SNAP)
            s, eps = s[keep], eps[keep]
        order = np.argsort(s)
        s, eps = s[order], eps[order]
        if s.size < 2:
            return math.nan
        # a stage's stress is its target within the servo's tolerance: snap to the ends
        lo = s[0] if abs(a - s[0]) <= SNAP * a else a
        hi = s[-1] if abs(b - s[-1]) <= SNAP * b else b
        if lo < s[0] or hi > s[-1] or not hi > lo:
            return math.nan
        return float(fits.constrained_modulus(s, eps, lo, hi)["Es"])

    def plot(self, path):
        """e - log sigma_v of the whole history, one colour per branch, Es written."""
        from ..calibrate import fits
        from ..io.plots import plot_oedometer

        h = self.history()
        on = h["sigma_v"] > 0
        sv, e = h["sigma_v"][on], h["void_ratio"][on]
        branches = fits.split_branches(sv, tol=0.05 * float(np.ptp(sv))) if sv.size > 1 else None
        s = self.summary()
        es = s.get("Es")
        return plot_oedometer(path, sv, e, branches=branches,
                              es=es if es is not None and math.isfinite(es) else None,
                              es_range=tuple(s["es_range"]) if "es_range" in s else None,
                              title=f"oedometer, {self.world.n} particles")

    def run(self, out_dir=None) -> dict:
        result = super().run(out_dir)
        if self.out is not None and self.make_plot and self.rows:
            self.plot(self.out / "oedometer.png")
        return result
