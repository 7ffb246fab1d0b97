"""Element test in a periodic cell: isotropic compression, then biaxial (2D) or
triaxial (3D) shear at a constant axial strain rate with the lateral stresses
held by a servo (YADE's PeriTriaxController; PFC's periodic vessel).

No walls: the cell's strain rates are the controls, and the measured stress is the
Love-Weber stress of the contacts (``World.stress``).  Stresses and strains are
compression positive.

The servo sets, on each stress-controlled axis d, the strain rate that would close
the stress error within a response time T if the packing deformed affinely:

    rate_d = (sigma_d - target_d) / (K_d T),   K_d = (1/V) sum_c k_c (n_d l_d)^2

with k_c = f_n / overlap the contact's secant normal stiffness and l the branch
vector (the affine normal-spring stiffness of sigma_dd against the strain along
d).  Real packings are softer than affine, so the estimate errs on the slow side:
the stress approaches its target in T or more.  While shearing, the servo adds a
feed-forward: the axis's own strain rate averaged over the last
``feed_forward_updates`` updates, so a cell that keeps dilating at a steady rate
holds its stress without the lag rate K T of the law above (the PI law of the
wall servo, tidem.lab.servo).  The rate is
capped so that the inertial number ``rate d sqrt(rho / target)`` stays below
``inertial_number`` (quasi-static shearing, GDR MiDi 2004).
"""

from __future__ import annotations

import math

import numpy as np

from ..generate.psd import solid_volume
from .measures import unbalanced_force_ratio

# servo updates the shear's feed-forward averages its strain rates over: its poles
# are real for a loop gain of 4 / 40 = 1 / response_servos or more (tidem.lab.servo)
FEED_FORWARD_UPDATES = 40

# equilibrium: mean unbalanced force below 1 % of the mean contact force
UNBALANCED_TOLERANCE = 0.01

# the servo for shearing at I ~ 1e-3: an update every 5 steps, the response in 2
# updates, the feed-forward over 40 (200 steps).  The default (T = 500 steps) lags by
# tens of percent there (measured on a dense 400-disk sample: sigma3 30 % high on
# average, 55 % at most); on the same sample (I = 1e-3, periodic_vs_walls) every
# 20 steps and T = 40 steps held it within 0.78 % on average, 2.2 % at most, every
# 10 steps 0.26 / 0.77 %, and these settings 0.14 / 0.47 %: the Love-Weber stress
# of a small packing moves with each rearrangement, only a quick servo follows it
QUICK_SERVO = {"servo_every": 5, "response_servos": 2.0, "feed_forward_updates": 40}


class PeriodicCellTest:
    """Two phases on a world periodic along every axis, with no gravity:

    ``compress()``: every axis servoed to ``confining`` until the stress is within
    ``stress_tolerance`` of it and the packing is in equilibrium (mean unbalanced
    force over mean contact force below ``unbalanced_tolerance``);
    ``shear(axial_strain)``: the ``axis`` shortens at ``axial_strain_rate`` (true
    strain rate) while the other axes keep ``confining``; with ``free_shear`` the
    cell also shears (simple shear ``L[a, b]``, a < b) to hold every shear stress
    at zero, as frictionless walls do (YADE's ``Peri3dController`` with the shear
    stresses prescribed), instead of keeping its rectangular shape.

    ``history`` gets a record every ``record_every`` steps: phase, step, time,
    axial and volumetric strain (logarithmic, from the start of the phase),
    sigma (the diagonal), sigma1 (axial), sigma3 (mean lateral), p, q = sigma1 -
    sigma3, stress ratio q / p, mobilised friction (sigma1 - sigma3)/(sigma1 +
    sigma3), shear_stress (the largest |sigma_ab|, a < b), coordination number,
    unbalanced force ratio, cell size, cell_shear (the largest |H_ab| / H_bb).
    """

    def __init__(self, world, confining: float, axial_strain_rate: float = 0.01,
                 axis: int = -1, inertial_number: float = 1e-3,
                 max_strain_rate: float | None = None, servo_every: int = 50,
                 response_servos: float = 10.0, stress_tolerance: float = 0.005,
                 unbalanced_tolerance: float = UNBALANCED_TOLERANCE, record_every: int | None = None,
                 feed_forward_updates: int | None = FEED_FORWARD_UPDATES, ramp_steps: int = 0,
                 free_shear: bool = False):
        if not (world.any_periodic and all(world.periodic)):
            raise ValueError("PeriodicCellTest: the world must be periodic along every axis "
                             "(World(periodic=True))")
        if np.any(world.gravity != 0.0):
            raise ValueError("PeriodicCellTest: gravity must be zero in a periodic element test")
        if not confining > 0:
            raise ValueError(f"PeriodicCellTest: confining stress must be > 0, got {confining}")
        if not axial_strain_rate > 0:
            raise ValueError("PeriodicCellTest: axial_strain_rate must be > 0 (compression)")
        if servo_every < 1:
            raise ValueError("PeriodicCellTest: servo_every must be >= 1 step")
        if ramp_steps < 0:
            raise ValueError(f"PeriodicCellTest: ramp_steps must be >= 0, got {ramp_steps}")
        if feed_forward_updates is not None and not feed_forward_updates > 1:
            raise ValueError("PeriodicCellTest: feed_forward_updates must be > 1 (or None: off), "
                             f"got {feed_forward_updates}")
        self.w = world
        self.dim = world.dim
        self.axis = range(self.dim)[axis]
        self.lateral = [d for d in range(self.dim) if d != self.axis]
        self.confining = float(confining)
        self.axial_rate = float(axial_strain_rate)
        self.inertial_number = float(inertial_number)
        self.rate_cap = None if max_strain_rate is None else float(max_strain_rate)
        self.servo_every = int(servo_every)
        self.response_servos = float(response_servos)
        self.stress_tolerance = float(stress_tolerance)
        self.unbalanced_tolerance = float(unbalanced_tolerance)
        self.record_every = int(record_every or 10 * self.servo_every)
        self.feed_forward_updates = feed_forward_updates
        self.ramp_steps = int(ramp_steps)
        self.free_shear = bool(free_shear)
        # the shear components a < b the shear phase servos to zero stress with free_shear
        self._pairs = [(a, b) for a in range(self.dim) for b in range(a + 1, self.dim)]
        self._phase_start = 0
        self._feed = np.zeros((self.dim, self.dim))  # feed-forward velocity gradient (shear only)
        self.phase = "compress"
        self.history: list[dict] = []
        self._origin = None                 # cell size at the start of the phase
        self._peak = (-np.inf, 0.0)         # (mobilised friction, axial strain) at the peak
        self._servo_log: list[tuple] = []   # (step, eps1, sigma1, sigma3) at each servo update
        self._last_record = None

    # ------------------------------------------------------------------ measures
    def measure(self, unbalanced: bool = True) -> dict:
        """Stress, servo stiffness, coordination and (with ``unbalanced``) the
        unbalanced force ratio of the packing now (NaN without)."""
        w = self.w
        c = w.contact_forces(walls=False)
        vol = w.cell_volume()
        f, l, n = c["force"], c["branch"], c["normal"]
        sigma = np.einsum("ca,cb->ab", f, l) / vol          # Love-Weber, as World.stress
        fn = np.einsum("ca,ca->c", f, n)
        k = np.where(c["overlap"] > 0, fn / np.maximum(c["overlap"], 1e-300), 0.0)
        # K_ab = (1/V) sum_c k_c (n_a l_b)^2: d sigma_ab / d L_ab dt of the normal springs
        # (the diagonal: the axes' stiffness; a < b: the simple shear L_ab's, l || n)
        stiff = np.einsum("c,ca,cb->ab", k, n ** 2, l ** 2) / vol
        ratio = unbalanced_force_ratio(c, w.n, self.dim) if unbalanced else np.nan
        return {"sigma": sigma, "stiffness": stiff, "coordination": 2.0 * len(f) / max(1, w.n),
                "unbalanced": float(ratio)}

    def max_strain_rate(self) -> float:
        """The servo's largest strain rate: as given, or at the inertial number
        limit I d^-1 sqrt(p / rho)."""
        if self.rate_cap is not None:
            return self.rate_cap
        w = self.w
        r = w.radii
        rho = w.masses.sum() / solid_volume(r, self.dim)
        return self.inertial_number / (2.0 * r.mean()) * np.sqrt(self.confining / rho)

    def _servo_rate(self, d: int, m: dict, e: int | None = None) -> float:
        """The rate of L[d, e] (e = d: the axis's strain rate) that brings sigma[d, e]
        to its target: the confining stress on the axes, zero on a shear component."""
        e = d if e is None else e
        cap = self._cap
        err = m["sigma"][d, e] - (self.confining if d == e else 0.0)
        response = self.response_servos * self.servo_every * self.w.dt
        k = m["stiffness"][d, e]
        rate = err / (k * response) if k > 0 else np.sign(err) * cap
        if self.phase != "shear" or self.feed_forward_updates is None:
            return float(np.clip(rate, -cap, cap))
        rate = float(np.clip(self._feed[d, e] + rate, -cap, cap))
        self._feed[d, e] += (rate - self._feed[d, e]) / self.feed_forward_updates
        return rate

    # ------------------------------------------------------------------ protocol
    def compress(self, max_steps: int = 1_000_000) -> bool:
        """Isotropic compression to the confining stress; True once there (stress
        within tolerance and the packing in equilibrium), False at ``max_steps``."""
        self._enter("compress")
        done = self._loop(max_steps, self._compress_rates)
        self.w.set_cell_strain_rate(np.zeros(self.dim))   # the cell stops either way
        return done

    def shear(self, axial_strain: float, max_steps: int = 10_000_000,
              post_peak_strain: float | None = None) -> bool:
        """Axial compression to ``axial_strain`` (logarithmic) at the constant axial
        strain rate, lateral stresses held; True when the strain is reached, or,
        with ``post_peak_strain``, that much strain past the peak of the mobilised
        friction (checked every ``servo_every`` steps)."""
        if post_peak_strain is not None and not post_peak_strain > 0:
            raise ValueError(f"PeriodicCellTest: post_peak_strain must be > 0, got {post_peak_strain}")
        self._enter("shear")
        self._target_strain = float(axial_strain)
        self._post_peak = post_peak_strain
        self._peak = (-np.inf, 0.0)          # (mobilised friction, axial strain) at the peak
        self._servo_log = []                 # (step, eps1, sigma1, sigma3) at every servo update
        done = self._loop(max_steps, self._shear_rates)
        self.w.set_cell_strain_rate(np.zeros(self.dim))
        if done:
            self.phase = "done"
        return done

    def _enter(self, phase: str):
        self.phase = phase
        self._cap = self.max_strain_rate()
        self._feed = np.zeros((self.dim, self.dim))
        self._origin = self.w.cell_size()
        self._phase_start = self.w.step_count
        self._last_record = None

    def _compress_rates(self, m: dict):
        s = np.diag(m["sigma"])
        close = np.all(np.abs(s / self.confining - 1.0) < self.stress_tolerance)
        if close and m["unbalanced"] < self.unbalanced_tolerance:
            return None
        return [self._servo_rate(d, m) for d in range(self.dim)]

    def _shear_rates(self, m: dict):
        strain = self.strains()[0]
        s = np.diag(m["sigma"])
        self._servo_log.append((self.w.step_count, strain, float(s[self.axis]),
                                float(s[self.lateral].mean())))
        if strain >= self._target_strain or self._past_peak(m, strain):
            return None
        rates = np.diag([self._servo_rate(d, m) for d in range(self.dim)])
        rates[self.axis, self.axis] = -self.axial_rate * self._ramp()
        if self.free_shear:
            # zero shear stress, as the frictionless walls of the walled test: the
            # cell shears (simple shear L[a, b], a < b: H stays upper triangular)
            for a, b in self._pairs:
                rates[a, b] = self._servo_rate(a, m, b)
        return rates

    def _ramp(self) -> float:
        """The axial rate's fraction: it grows linearly over ``ramp_steps`` (as the
        walled test's platens), so the lateral servo follows the start of the
        shear instead of meeting a step in the rate."""
        if self.ramp_steps <= 0:
            return 1.0
        done = self.w.step_count - self._phase_start + 0.5 * self.servo_every
        return min(1.0, done / self.ramp_steps)

    def _past_peak(self, m: dict, strain: float) -> bool:
        s = np.diag(m["sigma"])
        s1, s3 = s[self.axis], s[self.lateral].mean()
        mobilised = (s1 - s3) / (s1 + s3) if s1 + s3 > 0 else -np.inf
        if mobilised > self._peak[0]:
            self._peak = (mobilised, strain)
        return self._post_peak is not None and strain - self._peak[1] >= self._post_peak

    def _loop(self, max_steps: int, rates_of) -> bool:
        w = self.w
        end = w.step_count + int(max_steps)
        while True:
            # the unbalanced force only where it is used: the compression's
            # equilibrium check and the history records (the shear's servo updates
            # come many times per record)
            m = self.measure(unbalanced=self.phase == "compress" or self._record_due())
            self._record(m)
            rates = rates_of(m)
            if rates is None:
                self._record(m if np.isfinite(m["unbalanced"]) else self.measure(), force=True)
                return True
            if w.step_count >= end:
                return False
            rates = np.asarray(rates, float)
            w.set_cell_velocity_gradient(rates if rates.ndim == 2 else np.diag(rates))
            w.run(steps=self.servo_every)

    # ------------------------------------------------------------------ records
    def strains(self) -> tuple[float, float]:
        """Axial and volumetric strain (logarithmic, compression positive) since
        the start of the current phase."""
        size = self.w.cell_size()
        eps = np.log(self._origin / size)
        return float(eps[self.axis]), float(eps.sum())

    def _record_due(self) -> bool:
        return self._last_record is None or \
            self.w.step_count - self._last_record >= self.record_every

    def _record(self, m: dict, force: bool = False):
        w = self.w
        if self._last_record == w.step_count or not (force or self._record_due()):
            return
        self._last_record = w.step_count
        s = np.diag(m["sigma"]).copy()
        s1 = float(s[self.axis])
        s3 = float(s[self.lateral].mean())
        p = float(s.mean())
        ea, ev = self.strains()
        self.history.append({
            "phase": self.phase, "step": w.step_count, "time": w.time, "axial_strain": ea,
            "volumetric_strain": ev, "sigma": s, "sigma1": s1, "sigma3": s3, "p": p,
            "q": s1 - s3, "stress_ratio": (s1 - s3) / p if p > 0 else np.nan,
            "mobilised_friction": (s1 - s3) / (s1 + s3) if s1 + s3 > 0 else np.nan,
            "shear_stress": float(max((abs(m["sigma"][a, b]) for a, b in self._pairs), default=0.0)),
            "coordination": m["coordination"], "unbalanced": m["unbalanced"],
            "cell_size": w.cell_size(), "cell_shear": self._cell_shear()})

    def _cell_shear(self) -> float:
        """Largest shear of the cell now: |H[a, b]| / H[b, b], a < b (zero unless free_shear)."""
        h = self.w.cell_matrix()
        return float(max((abs(h[a, b]) / h[b, b] for a, b in self._pairs), default=0.0))

    def peak_friction_angle(self) -> float:
        """Peak mobilised friction angle of the last shear [deg]:
        asin((sigma1 - sigma3) / (sigma1 + sigma3)) at its largest value (checked
        every ``servo_every`` steps); ``peak_strain`` is the axial strain there."""
        if not np.isfinite(self._peak[0]):
            raise ValueError("PeriodicCellTest: no shear yet (run shear first)")
        return math.degrees(math.asin(self._peak[0]))

    @property
    def peak_strain(self) -> float:
        return self._peak[1]

    def sigma3_deviation(self, skip_steps: int = 0) -> tuple[float, float]:
        """Mean and largest ``|sigma3 - confining| / confining`` of the last shear
        at every servo update (as the walled tests' checks), leaving out its first
        ``skip_steps`` steps."""
        log = self.servo_log()
        log = log[log[:, 0] - log[0, 0] >= skip_steps] if len(log) else log
        if not len(log):
            raise ValueError("PeriodicCellTest: no shear yet (run shear first)")
        dev = np.abs(log[:, 3] / self.confining - 1.0)
        return float(dev.mean()), float(dev.max())

    def servo_log(self) -> np.ndarray:
        """The last shear at every servo update: rows (step, axial strain, sigma1, sigma3)."""
        return np.array(self._servo_log, float).reshape(-1, 4)

    def history_arrays(self, phase: str | None = None) -> dict:
        """The history as numpy arrays (one per key), optionally of one phase."""
        rows = [h for h in self.history if phase is None or h["phase"] == phase]
        if not rows:
            return {}
        return {k: np.array([h[k] for h in rows]) for k in rows[0]}


# ---------------------------------------------------------------------- samples
def periodic_sample(psd, size, porosity: float, rng, material: dict, *, recipe: str = "dense",
                    local_damping: float = 0.7, dt_safety: float = 0.2, arch: str | None = None,
                    relax_steps: int | None = None, **world_options):
    """A random packing in a periodic cell of ``size`` at ``porosity``, no gravity:
    the periodic counterpart of :func:`tidem.generate.prep.random_box_sample`
    followed by :func:`~tidem.generate.prep.densify` (radius expansion).

    The particles are placed with shrunk radii by random insertion in the box
    (:func:`tidem.generate.packing.random_box`: with the same ``rng`` state the
    same cloud as ``random_box_sample`` in a box of that size), then grown to the
    target porosity (:func:`tidem.generate.prep.grow_radii`) with the recipe's
    friction (dense: none; loose: the material's).  ``material``: keyword
    arguments of ``World.add_material`` plus ``name`` (default "grain").
    Returns the World; its first material is the particles'."""
    from ..core.world import World
    from ..generate import prep
    from ..generate.packing import random_box

    size = np.asarray(size, float)
    dim = len(size)
    pk = random_box(np.zeros(dim), size, psd, rng, porosity=porosity)
    w = World(dim=dim, domain=(np.zeros(dim), size), gravity=np.zeros(dim), periodic=True,
              local_damping=local_damping, dt_safety=dt_safety, arch=arch,
              capacity=max(16, len(pk.radii)),
              max_radius=float(np.max(pk.radii)) * pk.radius_expansion, **world_options)
    mat = dict(material)
    name = mat.pop("name", "grain")
    w.add_material(name, **mat)
    w.add_particles(pk.positions, pk.radii, material=name)
    with prep.recipe_friction(w, name, recipe):
        prep.grow_radii(w, pk.radius_expansion, relax_steps or prep.RELAX_STEPS)
    return w


def cell_porosity(world) -> float:
    """1 - solid volume / cell volume (2D: areas)."""
    return 1.0 - solid_volume(world.radii, world.dim) / world.cell_volume()


def prepare_periodic(test: PeriodicCellTest, material: str | None = None, recipe: str = "dense",
                     max_steps: int = 1_000_000) -> dict:
    """Isotropic consolidation of a periodic packing to ``test.confining`` as
    :func:`tidem.generate.prep.prepare` does it in walls: with the recipe's
    friction (dense: frictionless), then with the material's again.  Returns
    ``converged``, ``steps``, ``porosity``, ``CN`` (coordination number) and
    ``cell_size``."""
    from ..generate import prep

    w = test.w
    name = material or w.materials[0]["name"]
    start = w.step_count
    with prep.recipe_friction(w, name, recipe):
        first = test.compress(max_steps)
    done = test.compress(max_steps) and first
    return {"converged": done, "steps": w.step_count - start, "porosity": cell_porosity(w),
            "CN": test.measure()["coordination"], "cell_size": w.cell_size().tolist()}


# ---------------------------------------------------------------------- walls against cell
def compare_with_walls(psd, size, porosity: float, seed: int, material: dict, sigma3: float,
                       inertial_number: float = 1e-3, max_strain: float = 0.1,
                       post_peak_strain: float | None = 0.02,
                       lateral_rate_cap: float | None = None, free_shear: bool = True,
                       arch: str | None = None) -> dict:
    """The same sample sheared in walls and in a periodic cell; their peak
    friction angles.

    Both start from one cloud (:func:`tidem.generate.packing.random_box` in a box of
    ``size`` with ``np.random.default_rng(seed)``), are grown frictionless to
    ``porosity`` (dense recipe) and consolidated to ``sigma3``, frictionless and
    then with the material's friction.  The walled one is a :class:`~tidem.lab.biaxial.Biaxial`
    (2D) or an :class:`~tidem.lab.biaxial.AxialCompression` of a box (3D),
    frictionless walls, the lateral ones servoed; the periodic one a
    :class:`PeriodicCellTest`.  Both shear along the last axis at the strain rate
    of ``inertial_number`` at ``sigma3`` (seed 003 §2.3) to ``max_strain``, or
    ``post_peak_strain`` past the peak; the lateral servo may strain the sample
    at up to ``lateral_rate_cap`` times the axial rate in both (a dense sample
    dilates: its lateral rate exceeds the axial one; default
    :data:`tidem.lab.biaxial.LATERAL_RATE_CAP`).  The walled test's damping acts
    on the velocity relative to the walls' affine field, as the cell's does
    relative to its own (``AxialCompression``).  The peak friction angle is
    asin((sigma1 - sigma3) / (sigma1 + sigma3)) at the largest stress ratio: wall
    stresses (seed 001 eq. 4-5) in walls, the Love-Weber stress in the cell.
    With ``free_shear`` (the default) the cell's shear stress is servoed to zero
    while it shears, as the walled sample's frictionless walls hold it (their
    tractions are normal: its mean shear stress is zero); without, the cell keeps
    its shape and carries what shear stress the packing develops.

    Returns ``{"walls": {...}, "periodic": {...}, "difference_deg": phi_walls - phi_periodic,
    "difference_window_deg"}``, each with n (particles), porosity, CN after
    consolidation, phi_peak_deg, eps1_at_peak (the largest sample: walls every 50
    steps, the cell at every servo update), phi_peak_window_deg and
    eps1_at_window_peak (the largest mean over windows of ``PEAK_WINDOW`` axial
    strain, which does not depend on the sampling), steps, ``curve`` (eps1 and the mobilised friction angle
    phi_deg, arrays), and the deviation of sigma3 from its target (mean, max;
    walls: at the checks of the shear, every 50 steps; cell: at its servo updates,
    :meth:`PeriodicCellTest.sigma3_deviation`)."""
    from ..calibrate.fits import mobilised_friction_angle
    from ..generate import prep
    from .biaxial import LATERAL_RATE_CAP, AxialCompression, Biaxial
    from .cases import rate_for_inertial_number

    size = np.asarray(size, float)
    dim = len(size)
    sample = prep.random_box_sample(psd, np.zeros(dim), size, porosity,
                                    np.random.default_rng(seed), material, arch=arch)
    # both to equilibrium (the cell's unbalanced force criterion): walls alone hold
    # sigma3 before the packing inside settles (tidem.lab.protocol.consolidation_phase)
    report = prep.prepare(sample, sigma3, recipe="dense", unbalanced=UNBALANCED_TOLERANCE)
    w = sample.world
    rate = rate_for_inertial_number(w, sigma3, inertial_number)
    cls = Biaxial if dim == 2 else AxialCompression
    start = w.step_count
    lateral_rate_cap = LATERAL_RATE_CAP if lateral_rate_cap is None else lateral_rate_cap
    test = cls(sample, sigma3=sigma3, strain_rate=rate, max_strain=max_strain,
               post_peak_strain=post_peak_strain, consolidate=False, ramp_steps=500,
               history_every=1000, lateral_rate_cap=lateral_rate_cap)
    test.run(None)
    s = test.summary()
    checks = np.array(test.state["checks"], float)          # step, eps1, sigma1/sigma3, sigma3
    walls = {"n": w.n, "porosity": report["porosity"], "CN": report["CN"],
             "phi_peak_deg": float(mobilised_friction_angle([s["peak_stress_ratio"]], [1.0])[0]),
             "eps1_at_peak": s["eps1_at_peak"], "steps": w.step_count - start,
             "sigma3_deviation_mean": s["sigma3_deviation_mean"],
             "sigma3_deviation_max": s["sigma3_deviation_max"],
             "love_weber_error_max_to_peak": s["love_weber_error_max_to_peak"],
             **_window_peak(checks[:, 1], (checks[:, 2] - 1.0) / (checks[:, 2] + 1.0)),
             "curve": {"eps1": checks[:, 1],
                       "phi_deg": mobilised_friction_angle(checks[:, 2], np.ones(len(checks)))}}
    w.destroy()

    wp = periodic_sample(psd, size, porosity, np.random.default_rng(seed), material, arch=arch)
    cell = PeriodicCellTest(wp, confining=sigma3, axial_strain_rate=rate,
                            max_strain_rate=lateral_rate_cap * rate, ramp_steps=500,
                            record_every=100, free_shear=free_shear, **QUICK_SERVO)
    prepared = prepare_periodic(cell)
    start = wp.step_count
    cell.shear(max_strain, post_peak_strain=post_peak_strain)
    h = cell.history_arrays("shear")
    deviation = cell.sigma3_deviation()
    log = cell.servo_log()
    periodic = {"n": wp.n, "porosity": prepared["porosity"], "CN": prepared["CN"],
                "phi_peak_deg": cell.peak_friction_angle(), "eps1_at_peak": cell.peak_strain,
                "steps": wp.step_count - start, "converged": prepared["converged"],
                "sigma3_deviation_mean": deviation[0], "sigma3_deviation_max": deviation[1],
                "cell_shear_max": float(h["cell_shear"].max()),
                **_window_peak(log[:, 1], (log[:, 2] - log[:, 3]) / (log[:, 2] + log[:, 3])),
                "curve": {"eps1": h["axial_strain"],
                          "phi_deg": np.degrees(np.arcsin(h["mobilised_friction"]))}}
    wp.destroy()
    return {"walls": walls, "periodic": periodic,
            "difference_deg": walls["phi_peak_deg"] - periodic["phi_peak_deg"],
            "difference_window_deg": walls["phi_peak_window_deg"] - periodic["phi_peak_window_deg"]}


# axial strain over which compare_with_walls averages the mobilised friction for
# its windowed peak (tidem.calibrate.fits.strain_window_peak)
PEAK_WINDOW = 0.0025


def _window_peak(eps1, mobilised) -> dict:
    from ..calibrate.fits import strain_window_peak

    peak, at = strain_window_peak(eps1, mobilised, PEAK_WINDOW)
    return {"phi_peak_window_deg": math.degrees(math.asin(peak)), "eps1_at_window_peak": at}

