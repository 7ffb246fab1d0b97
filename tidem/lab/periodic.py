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

# servo updates the shear's feed-forward averages its strain rates over: its poles
# are real for a loop gain of 4 / 40 = 1 / response_servos or more (tidem.lab.servo)
FEED_FORWARD_UPDATES = 40


class PeriodicCellTest:
    """Two phases on a world periodic along every axis, with no gravity:

    ``compress()``: every axis servoed to ``confining`` until the stress is within
    ``stress_tolerance`` of it and the packing is in equilibrium (mean unbalanced
    force over mean contact force below ``unbalanced_tolerance``);
    ``shear(axial_strain)``: the ``axis`` shortens at ``axial_strain_rate`` (true
    strain rate) while the other axes keep ``confining``.

    ``history`` gets a record every ``record_every`` steps: phase, step, time,
    axial and volumetric strain (logarithmic, from the start of the phase),
    sigma (the diagonal), sigma1 (axial), sigma3 (mean lateral), p, q = sigma1 -
    sigma3, stress ratio q / p, mobilised friction (sigma1 - sigma3)/(sigma1 +
    sigma3), coordination number, unbalanced force ratio, cell size.
    """

    def __init__(self, world, confining: float, axial_strain_rate: float = 0.01,
                 axis: int = -1, inertial_number: float = 1e-3,
                 max_strain_rate: float | None = None, servo_every: int = 50,
                 response_servos: float = 10.0, stress_tolerance: float = 0.005,
                 unbalanced_tolerance: float = 0.01, record_every: int | None = None,
                 feed_forward_updates: int | None = FEED_FORWARD_UPDATES):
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
        self._feed = np.zeros(self.dim)     # feed-forward strain rate per axis (shear only)
        self.phase = "compress"
        self.history: list[dict] = []
        self._origin = None                 # cell size at the start of the phase
        self._peak = (-np.inf, 0.0)         # (mobilised friction, axial strain) at the peak
        self._last_record = None

    # ------------------------------------------------------------------ measures
    def measure(self) -> dict:
        """Stress, servo stiffness, coordination and unbalanced force of the packing now."""
        w = self.w
        c = w.contact_forces(walls=False)
        vol = w.cell_volume()
        f, l, n = c["force"], c["branch"], c["normal"]
        sigma = np.einsum("ca,cb->ab", f, l) / vol          # Love-Weber, as World.stress
        fn = np.einsum("ca,ca->c", f, n)
        k = np.where(c["overlap"] > 0, fn / np.maximum(c["overlap"], 1e-300), 0.0)
        stiff = (k[:, None] * (n * l) ** 2).sum(axis=0) / vol
        net = np.zeros((w.n, self.dim))
        np.add.at(net, c["j"], f)
        np.add.at(net, c["i"], -f)
        mean_contact = np.linalg.norm(f, axis=1).mean() if len(f) else 0.0
        unbalanced = (np.linalg.norm(net, axis=1).mean() / mean_contact) if mean_contact > 0 \
            else np.inf
        return {"sigma": sigma, "stiffness": stiff, "coordination": 2.0 * len(f) / max(1, w.n),
                "unbalanced": float(unbalanced)}

    def max_strain_rate(self) -> float:
        """The servo's largest strain rate: as given, or at the inertial number
        limit I d^-1 sqrt(p / rho)."""
        if self.rate_cap is not None:
            return self.rate_cap
        w = self.w
        r = w.radii
        rho = w.masses.sum() / solid_volume(r, self.dim)
        return self.inertial_number / (2.0 * r.mean()) * np.sqrt(self.confining / rho)

    def _servo_rate(self, d: int, m: dict) -> float:
        cap = self._cap
        err = m["sigma"][d, d] - self.confining
        response = self.response_servos * self.servo_every * self.w.dt
        k = m["stiffness"][d]
        rate = err / (k * response) if k > 0 else np.sign(err) * cap
        if self.phase != "shear" or self.feed_forward_updates is None:
            return float(np.clip(rate, -cap, cap))
        rate = float(np.clip(self._feed[d] + rate, -cap, cap))
        self._feed[d] += (rate - self._feed[d]) / self.feed_forward_updates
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
        done = self._loop(max_steps, self._shear_rates)
        self.w.set_cell_strain_rate(np.zeros(self.dim))
        if done:
            self.phase = "done"
        return done

    def _enter(self, phase: str):
        self.phase = phase
        self._cap = self.max_strain_rate()
        self._feed = np.zeros(self.dim)
        self._origin = self.w.cell_size()
        self._last_record = None

    def _compress_rates(self, m: dict):
        s = np.diag(m["sigma"])
        close = np.all(np.abs(s / self.confining - 1.0) < self.stress_tolerance)
        if close and m["unbalanced"] < self.unbalanced_tolerance:
            return None
        return [self._servo_rate(d, m) for d in range(self.dim)]

    def _shear_rates(self, m: dict):
        strain = self.strains()[0]
        if strain >= self._target_strain or self._past_peak(m, strain):
            return None
        rates = [self._servo_rate(d, m) for d in range(self.dim)]
        rates[self.axis] = -self.axial_rate
        return rates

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
            m = self.measure()
            self._record(m)
            rates = rates_of(m)
            if rates is None:
                self._record(m, force=True)
                return True
            if w.step_count >= end:
                return False
            w.set_cell_strain_rate(rates)
            w.run(steps=self.servo_every)

    # ------------------------------------------------------------------ records
    def strains(self) -> tuple[float, float]:
        """Axial and volumetric strain (logarithmic, compression positive) since
        the start of the current phase."""
        size = self.w.cell_size()
        eps = np.log(self._origin / size)
        return float(eps[self.axis]), float(eps.sum())

    def _record(self, m: dict, force: bool = False):
        w = self.w
        if self._last_record == w.step_count or (
                not force and self._last_record is not None
                and w.step_count - self._last_record < self.record_every):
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
            "coordination": m["coordination"], "unbalanced": m["unbalanced"],
            "cell_size": w.cell_size()})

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
                       post_peak_strain: float | None = 0.02, lateral_rate_cap: float = 4.0,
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
    dilates: its lateral rate exceeds the axial one).  The peak friction angle is
    asin((sigma1 - sigma3) / (sigma1 + sigma3)) at the largest stress ratio: wall
    stresses (seed 001 eq. 4-5) in walls, the Love-Weber stress in the cell.

    Returns ``{"walls": {...}, "periodic": {...}, "difference_deg": phi_walls - phi_periodic}``,
    each with n (particles), porosity, CN after consolidation, phi_peak_deg,
    eps1_at_peak, steps, ``curve`` (eps1 and the mobilised friction angle
    phi_deg, arrays), and the deviation of sigma3 from its target (mean, max;
    walls: at the checks of the shear, cell: at its history records)."""
    from ..calibrate.fits import mobilised_friction_angle
    from ..generate import prep
    from .biaxial import AxialCompression, Biaxial
    from .cases import rate_for_inertial_number

    size = np.asarray(size, float)
    dim = len(size)
    sample = prep.random_box_sample(psd, np.zeros(dim), size, porosity,
                                    np.random.default_rng(seed), material, arch=arch)
    report = prep.prepare(sample, sigma3, recipe="dense")
    w = sample.world
    rate = rate_for_inertial_number(w, sigma3, inertial_number)
    cls = Biaxial if dim == 2 else AxialCompression
    start = w.step_count
    lateral = [a for a in range(dim) if a != sample.specimen.axial_axis]
    # each of the two walls of a lateral axis moves at most at half the cap's strain rate
    cap = 0.5 * lateral_rate_cap * rate * float(min(size[lateral]))
    test = cls(sample, sigma3=sigma3, strain_rate=rate, max_strain=max_strain,
               post_peak_strain=post_peak_strain, consolidate=False, ramp_steps=500,
               history_every=1000, servo_cap=cap)
    test.run(None)
    s = test.summary()
    checks = np.array(test.state["checks"], float)          # step, eps1, sigma1/sigma3, sigma3
    walls = {"n": w.n, "porosity": report["porosity"], "CN": report["CN"],
             "phi_peak_deg": float(mobilised_friction_angle([s["peak_stress_ratio"]], [1.0])[0]),
             "eps1_at_peak": s["eps1_at_peak"], "steps": w.step_count - start,
             "sigma3_deviation_mean": s["sigma3_deviation_mean"],
             "sigma3_deviation_max": s["sigma3_deviation_max"],
             "curve": {"eps1": checks[:, 1],
                       "phi_deg": mobilised_friction_angle(checks[:, 2], np.ones(len(checks)))}}
    w.destroy()

    wp = periodic_sample(psd, size, porosity, np.random.default_rng(seed), material, arch=arch)
    # a servo ten times as quick as the default (updates every 20 steps, response
    # 2 updates): at the default's T = 500 steps its lag rate K T exceeds sigma3
    # itself at I = 1e-3 (measured: sigma3 30 % high on average, 55 % at most)
    cell = PeriodicCellTest(wp, confining=sigma3, axial_strain_rate=rate,
                            max_strain_rate=lateral_rate_cap * rate, servo_every=20,
                            response_servos=2.0, feed_forward_updates=20, record_every=100)
    prepared = prepare_periodic(cell)
    start = wp.step_count
    cell.shear(max_strain, post_peak_strain=post_peak_strain)
    h = cell.history_arrays("shear")
    periodic = {"n": wp.n, "porosity": prepared["porosity"], "CN": prepared["CN"],
                "phi_peak_deg": cell.peak_friction_angle(), "eps1_at_peak": cell.peak_strain,
                "steps": wp.step_count - start, "converged": prepared["converged"],
                "sigma3_deviation_mean": float(np.mean(np.abs(h["sigma3"] / sigma3 - 1.0))),
                "sigma3_deviation_max": float(np.max(np.abs(h["sigma3"] / sigma3 - 1.0))),
                "curve": {"eps1": h["axial_strain"],
                          "phi_deg": np.degrees(np.arcsin(h["mobilised_friction"]))}}
    wp.destroy()
    return {"walls": walls, "periodic": periodic,
            "difference_deg": walls["phi_peak_deg"] - periodic["phi_peak_deg"]}

