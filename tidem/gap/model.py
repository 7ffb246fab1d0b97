"""A closed-form biaxial model with the catalogued effects built in: curves in milliseconds.

:class:`EffectModel` extends the shape of :class:`tidem.calibrate.synthetic.ClosedFormBiaxial`
(Bathurst & Rothenburg 1988 elastic constants of a disk packing from kn and ks/kn; peak
friction from the contact friction mu; a Duncan & Chang 1970 hyperbola to the peak) with
knobs standing for what DEM shows each unmodelled effect does to a biaxial curve, so that
the gap diagnosis (:mod:`.diagnosis`) can be exercised on a withheld-effect suite in
seconds.  Each knob is a stand-in of the right sign and shape, not a derivation:

* ``mu_r`` (rolling resistance, grain shape): a higher peak friction angle and a stronger
  dilatancy than sliding friction alone gives, ``delta phi = 20 deg mu_r / (mu_r + 0.1)``,
  dilatancy multiplied by ``1 + 3 mu_r / (mu_r + 0.1)`` (rolling resistance raises both,
  Iwashita & Oda 1998; the extra dilatancy is what the contact friction cannot mimic);
* ``breakage`` (grain crushing, seeds 003/004): a broken fraction growing with pressure,
  ``f = breakage sigma3 / 100 kPa`` (capped at 0.9), lowering the peak friction by
  ``0.35 f`` of its sine and the dilatancy by ``f`` of itself, and adding a contraction
  ``0.3 f eps1`` (a curved strength envelope and less dilation at high pressure);
* ``size_factor`` (up-scaling, seed 002): ``s >= 1``, fewer grains across the sample: a
  brittle response, the peak reached at a smaller strain and a post-peak softening of
  ``0.12 (s - 1)`` of the peak (capped at 0.6);
* ``stiffness_exponent`` (not in the catalogue: a pressure-dependent contact stiffness,
  the Hertz-Mindlin law gives 1/3): the moduli scale as ``(sigma3 / 100 kPa)^n``.

Neutral values (0, 0, 1, 0) give the ClosedFormBiaxial curves.  ``noise`` adds a seeded
relative scatter to q and eps_v (seeded by ``noise_seed`` and the parameter values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["EffectModel", "NEUTRAL", "P_REF"]

P_REF = 100e3
FAILURE_RATIO = 0.9
NEUTRAL = {"mu_r": 0.0, "breakage": 0.0, "size_factor": 1.0, "stiffness_exponent": 0.0}


@dataclass
class EffectModel:
    """Curves at ``pressures`` [Pa] up to ``max_strain`` (``points`` per curve)."""

    pressures: tuple = (50e3, 100e3, 200e3, 400e3)
    max_strain: float = 0.05
    points: int = 61
    noise: float = 0.0
    noise_seed: int = 0
    defaults: dict = field(default_factory=lambda: {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5, **NEUTRAL})
    calls: int = field(default=0, compare=False)

    def key(self) -> str:
        return (f"gap_effect_model:{tuple(self.pressures)}:{self.max_strain!r}:{self.points}:"
                f"{self.noise!r}:{self.noise_seed}:{sorted(self.defaults.items())}")

    def with_pressures(self, pressures) -> "EffectModel":
        return EffectModel(tuple(pressures), self.max_strain, self.points, self.noise, self.noise_seed,
                           dict(self.defaults))

    def curve(self, p: dict, s3: float, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, kn, mu = p["ks_kn"], p["kn"], p["mu"]
        nu = (1.0 - a) / (4.0 + a)
        E = kn * (2.0 + 3.0 * a) / (4.0 + a) * (s3 / P_REF) ** p["stiffness_exponent"]
        sin_phi = 1.2 * mu / (1.0 + 1.2 * mu)
        mu_r = max(p["mu_r"], 0.0)
        phi = math.asin(min(sin_phi, 0.99)) + math.radians(20.0) * mu_r / (mu_r + 0.1)
        broken = min(max(p["breakage"], 0.0) * s3 / P_REF, 0.9)
        sin_phi = min(math.sin(min(phi, math.radians(80.0))), 0.99) * (1.0 - 0.35 * broken)
        sin_psi = 0.5 * sin_phi * (1.0 + 3.0 * mu_r / (mu_r + 0.1)) * (1.0 - broken)
        q_peak = 2.0 * sin_phi / (1.0 - sin_phi) * s3
        s = max(p["size_factor"], 1.0)
        brittle = 1.0 + 2.0 * (s - 1.0)            # peak reached brittle-fast: a stiffer approach
        eps_q = q_peak / E                         # strain scale of the hyperbola
        q = eps / (1.0 / E + eps * FAILURE_RATIO / q_peak * brittle)
        softening = min(0.12 * (s - 1.0), 0.6)
        if softening > 0.0:
            eps_peak = 3.0 * eps_q / brittle
            ramp = np.clip((eps - eps_peak) / (4.0 * eps_peak), 0.0, 1.0)
            q = q * (1.0 - softening * ramp * ramp * (3.0 - 2.0 * ramp))     # smoothstep: no kink
        eps_v = (1.0 - 2.0 * nu) * eps - sin_psi * eps ** 2 / (eps + eps_q) + 0.3 * broken * eps
        return q, eps_v

    def curves(self, values: dict) -> list[dict]:
        p = {**self.defaults, **{("mu" if k == "friction" else k): float(v) for k, v in values.items()}}
        eps = np.linspace(0.0, self.max_strain, self.points)
        rng = None
        if self.noise:
            from ..calibrate.cache import point_key

            rng = np.random.default_rng(int(point_key(f"noise{self.noise_seed}", p)[:16], 16))
        from ..calibrate.synthetic import noisy_curves

        return noisy_curves(self.pressures, eps, lambda s3: self.curve(p, s3, eps), self.noise, rng)

    def __call__(self, values: dict) -> dict:
        self.calls += 1
        return {"curves": self.curves(values), "n_particles": 0, "seconds": 0.0}
