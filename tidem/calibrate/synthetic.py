"""A closed-form stand-in for the lab simulator: biaxial curves in milliseconds.

:class:`ClosedFormBiaxial` maps kn, ks/kn and mu to q - eps1 and eps_v - eps1
curves in the layout of :class:`.simulator.LabSimulator`'s results, so that the
calibration machinery (designs, surfaces, objective, cache, executors, the
command line) can be exercised and timed without a DEM run, and a calibration
case can be checked in seconds (``simulator: closed_form``).  It is a model of
the right shape, not of any material:

* elastic constants of a random isotropic disk packing in terms of the contact
  stiffnesses (Bathurst & Rothenburg 1988, 2D): ``nu = (1 - a) / (4 + a)``,
  ``E = kn (2 + 3 a) / (4 + a)`` per unit thickness, with ``a = ks / kn``;
* peak strength from the contact friction, ``sin phi = 1.2 mu / (1 + 1.2 mu)``,
  ``q_peak = 2 sin phi / (1 - sin phi) sigma3``;
* a hyperbola to the peak (Duncan & Chang 1970, failure ratio 0.9):
  ``q = eps1 / (1 / E + eps1 R_f / q_peak)``;
* volumetric strain elastic at first, ``(1 - 2 nu) eps1``, then dilating with
  ``sin psi = sin phi / 2``: ``eps_v = (1 - 2 nu) eps1 - sin psi eps1^2 / (eps1 + q_peak / E)``.

``noise`` adds a relative scatter to q and eps_v that depends on the parameter
values (seeded by them, so it is reproducible), as a DEM curve's does on its
packing: a small change of a parameter gives a different, not a nearby, wiggle.

kn, ks/kn and mu are all identifiable from q and eps_v together (E and nu from
the initial slopes, mu from the peak), which is what a recovery test needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ClosedFormBiaxial"]

FAILURE_RATIO = 0.9


def noisy_curves(pressures, eps, curve, noise: float = 0.0, rng=None) -> list[dict]:
    """The closed-form models' curves in the simulators' layout: ``curve(sigma3)``
    gives q and eps_v on ``eps``; with ``rng``, relative scatter ``noise`` on q and
    ``noise`` times the largest |eps_v| on eps_v (packing-like scatter)."""
    out = []
    for s3 in pressures:
        q, eps_v = curve(float(s3))
        if rng is not None:
            q = q * (1.0 + noise * rng.standard_normal(q.size))
            eps_v = eps_v + noise * np.max(np.abs(eps_v)) * rng.standard_normal(eps.size)
        out.append({"sigma3": float(s3), "eps1": eps.tolist(), "q": q.tolist(), "eps_v": eps_v.tolist()})
    return out


@dataclass
class ClosedFormBiaxial:
    """Curves at ``pressures`` [Pa] up to ``max_strain`` (``points`` per curve);
    defaults stand for parameters that are not given."""

    pressures: tuple = (100e3, 200e3)
    max_strain: float = 0.02
    points: int = 41
    noise: float = 0.0
    defaults: dict = field(default_factory=lambda: {"kn": 5e7, "ks_kn": 1.0, "mu": 0.5})
    calls: int = field(default=0, compare=False)

    def key(self) -> str:
        return f"closed_form_biaxial:{tuple(self.pressures)}:{self.max_strain!r}:{self.points}:{self.noise!r}"

    def _rng(self, values: dict) -> np.random.Generator:
        from .cache import point_key

        return np.random.default_rng(int(point_key("noise", values)[:16], 16))

    def curves(self, values: dict) -> list[dict]:
        p = {**self.defaults, **{("mu" if k == "friction" else k): float(v) for k, v in values.items()}}
        a, kn, mu = p["ks_kn"], p["kn"], p["mu"]
        nu = (1.0 - a) / (4.0 + a)
        E = kn * (2.0 + 3.0 * a) / (4.0 + a)
        sin_phi = 1.2 * mu / (1.0 + 1.2 * mu)
        eps = np.linspace(0.0, self.max_strain, self.points)
        rng = self._rng(values) if self.noise else None

        def curve(s3):
            q_peak = 2.0 * sin_phi / (1.0 - sin_phi) * s3
            q = eps / (1.0 / E + eps * FAILURE_RATIO / q_peak)
            return q, (1.0 - 2.0 * nu) * eps - 0.5 * sin_phi * eps ** 2 / (eps + q_peak / E)

        return noisy_curves(self.pressures, eps, curve, self.noise, rng)

    def __call__(self, values: dict) -> dict:
        self.calls += 1
        return {"curves": self.curves(values), "n_particles": 0, "seconds": 0.0}
