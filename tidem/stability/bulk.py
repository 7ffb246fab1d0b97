"""The bulk friction angle of a fill's material against its contact friction,
phi(mu), and the strength reduction in bulk terms.

For a dry cohesionless slope the factor of safety is a statement about the
*bulk* friction angle: FoS = tan(phi) / tan(beta) (infinite slope), and the
strength-reduction FoS is the F for which tan(phi_F) = tan(phi) / F brings the
slope to failure (Dawson et al. 1999).  In a DEM material phi is not
proportional to the contact friction mu: interlocking gives disks a bulk angle
above zero at mu = 0, so dividing mu by F is not dividing tan(phi) by F.  The
bulk strength reduction therefore goes through a measured table phi(mu):

* :func:`biaxial_case` makes the lab case (tidem.lab: a biaxial test) of the
  fill's material, size distribution and porosity at a confining stress of the
  fill's order;
* :func:`measure_phi_table` prepares one sample as the fill is made (densified
  frictionless, consolidated with the material's friction) and shears it at
  each contact friction of a list (one World, one compilation; the lab
  runner's helpers, tidem.lab.cases), reading the peak and the critical-state
  (end of the test) friction angles of each curve
  (tidem.calibrate.fits.friction_angles);
* :class:`PhiTable` interpolates the table (tan(phi) linear in mu between the
  measured points) and converts: :meth:`PhiTable.friction_for_factor` is the
  contact friction mu_F with tan(phi(mu_F)) = tan(phi(mu)) / F,
  :meth:`PhiTable.bulk_factor` the bulk FoS tan(phi(mu)) / tan(phi(mu / F_c)) of
  a contact-friction FoS F_c.

Tables are JSON files (:meth:`PhiTable.write`, :meth:`PhiTable.read`) that keep
the conditions of the tests (material, PSD, porosity, stress, sample size) and
each test's porosity after consolidation, so a fill can be compared with them.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

__all__ = ["KINDS", "DEFAULT_FRICTIONS", "PhiTable", "biaxial_case", "measure_phi_table",
           "fill_stress"]

# peak: the largest mobilised angle of a test; critical: its mean over the last
# 20 % of the axial strain (the steady state the test reaches)
KINDS = ("peak", "critical")
DEFAULT_FRICTIONS = (0.8, 0.5, 0.35, 0.25, 0.15, 0.08, 0.0)
RESIDUAL_FRACTION = 0.2


def fill_stress(height: float, density: float, porosity: float, gravity: float = 9.81) -> float:
    """The vertical stress at mid-height of a fill ``height`` high (the stress
    level of its biaxial tests): (1 - n) rho g H / 2."""
    return (1.0 - porosity) * density * gravity * 0.5 * height


def biaxial_case(material: dict, psd: dict, porosity: float, sigma3: float, size=(0.3, 0.6),
                 contact: str = "linear", seed: int = 1, max_strain: float = 0.25,
                 inertial_number: float = 1e-3, membrane: float = 0.05, local_damping: float = 0.7,
                 dt_safety: float = 0.2, arch: str = "auto") -> dict:
    """The resolved lab case of a biaxial test of the fill's ``material`` (its
    World.add_material keywords with ``name``), ``psd`` (a PSD spec) densified to
    ``porosity`` (dense recipe, radius expansion: the way tidem.stability.slope
    compacts a fill) and sheared at ``sigma3`` [Pa] to ``max_strain``.  The side
    lines are a soft membrane, as in the biaxial_2d case (servo lag)."""
    from ..io import load_case

    mat = {k: v for k, v in material.items() if v is not None}
    mat.setdefault("name", "fill")
    mat["contact"] = contact
    case = {"name": "phi_of_mu", "dim": 2, "seed": seed, "arch": arch,
            "engine": {"local_damping": local_damping, "dt_safety": dt_safety},
            "materials": [mat],
            "specimen": {"shape": "box", "size": [float(size[0]), float(size[1])], "psd": psd,
                         "porosity": porosity, "method": "expansion", "recipe": "dense"},
            "test": {"type": "biaxial", "sigma3": [float(sigma3)], "strain_rate": "auto",
                     "inertial_number": inertial_number, "max_strain": max_strain,
                     "membrane": membrane, "ramp_steps": 500},
            "output": {"history_every": 100, "snapshot_every": 0, "snapshots": False,
                       "plots": False}}
    return load_case(case)


def _angles(curve: dict) -> dict:
    """Peak and critical-state friction angles of one shearing curve."""
    from ..calibrate import fits

    s3 = np.asarray(curve["sigma3_measured"], float)
    s1 = np.asarray(curve["q"], float) + s3
    fit = fits.friction_angles(s1, s3, residual_fraction=RESIDUAL_FRACTION, eps1=curve["eps1"])
    return {"peak": fit["phi_peak_deg"], "critical": fit["phi_residual_deg"],
            "critical_std": fit["phi_residual_std_deg"],
            "eps1_at_peak": float(np.asarray(curve["eps1"])[int(fit["peak_index"])])}


def _inner_porosity(sample) -> float:
    """The sample's porosity away from its walls, measured as a fill's is
    (tidem.stability.slope: the box one largest diameter inside the boundary)."""
    from .slope import _area_porosity

    w = sample.world
    lo, hi = sample.specimen.bounds()
    dmax = 2.0 * float(w.radii.max())
    return _area_porosity(w.positions, w.radii, lo + dmax, hi - dmax)


def measure_phi_table(case: dict, frictions=DEFAULT_FRICTIONS, arch: str | None = None,
                      log=None) -> "PhiTable":
    """phi(mu): the biaxial ``case`` (:func:`biaxial_case`) sheared at each
    contact friction of ``frictions`` from one sample prepared as a fill is:
    densified frictionless to the case's porosity (radius expansion), then
    consolidated with the material's own friction (the case's, the fill's before
    any reduction; a fill settles under gravity with it), so every test starts
    from the packing the strength reduction starts from and only the friction
    changes, as in a reduction; each test shears at once (no re-consolidation at
    its friction), the walls still servoed to the stress."""
    from ..lab import cases as LC

    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    sample, porosity = LC.build_sample(case, arch)
    w = sample.world
    rows = []
    try:
        densified = LC.densify(case, sample, porosity)            # frictionless (dense recipe)
        run = LC.plan_runs(case)[0]
        with_friction = {**case, "specimen": {**case["specimen"], "recipe": "loose"}}
        prepared = LC.consolidate(with_friction, sample, run.stress, densified)
        inner = _inner_porosity(sample)
        saved = sample.save()
        for mu in frictions:
            t1 = time.perf_counter()
            sample.restore(saved)
            w.set_material(sample.material, friction=float(mu))
            sample.friction = float(mu)
            test = LC.make_test(case, sample, run)
            # sheared from the fill's packing at once: a test that re-consolidated at a low
            # friction would first compact (to 0.157 at mu = 0 from 0.18) and be stronger
            # than the fill, which cannot compact so (it slides)
            test.do_consolidate = False
            test.snapshots = False
            test.run(None)
            curve = LC._shear_rows(test)        # the lab runner's own cut of the shearing rows
            a = _angles({"eps1": curve["eps1"], "q": curve["q"], "sigma3_measured": curve["sigma3"]})
            rows.append({"friction": float(mu), "phi_peak_deg": a["peak"],
                         "phi_critical_deg": a["critical"],
                         "phi_critical_std_deg": a["critical_std"],
                         "eps1_at_peak": a["eps1_at_peak"],
                         "porosity": float(curve["porosity"][0]),
                         "seconds": round(time.perf_counter() - t1, 1)})
            say(f"phi(mu): mu = {mu:g}: phi_peak {a['peak']:.2f} deg, critical "
                f"{a['critical']:.2f} deg, porosity {rows[-1]['porosity']:.4f} "
                f"({rows[-1]['seconds']:.0f} s)")
        n = int(w.n)
    finally:
        w.destroy()
    sp, t = case["specimen"], case["test"]
    material = {k: v for k, v in case["materials"][0].items() if v is not None}
    conditions = {"material": material, "psd": sp["psd"], "porosity_target": sp["porosity"],
                  "porosity_prepared": prepared["porosity"], "porosity_inner": inner,
                  "n_particles": n,
                  "size": sp["size"], "sigma3": t["sigma3"][0], "max_strain": t["max_strain"],
                  "inertial_number": t["inertial_number"], "membrane": t["membrane"],
                  "seed": case["seed"], "local_damping": case["engine"]["local_damping"],
                  "preparation": "densified frictionless, consolidated with the material's "
                                 "friction; sheared at each friction",
                  "critical": f"mean over the last {RESIDUAL_FRACTION:.0%} of the axial strain",
                  "seconds": round(time.perf_counter() - t0, 1)}
    return PhiTable(rows, conditions)


class PhiTable:
    """A measured phi(mu): ``rows`` (``friction``, ``phi_peak_deg``,
    ``phi_critical_deg``, ...), ``conditions`` of the tests.  ``kind`` chooses
    the angle the conversions use (:data:`KINDS`)."""

    def __init__(self, rows: list[dict], conditions: dict | None = None, kind: str = "peak"):
        if kind not in KINDS:
            raise ValueError(f"phi table: kind {kind!r} is not one of {', '.join(KINDS)}")
        rows = sorted(rows, key=lambda r: r["friction"])
        if len(rows) < 2:
            raise ValueError("phi table: needs at least two frictions")
        self.rows, self.conditions, self.kind = rows, dict(conditions or {}), kind
        self.mu = np.array([r["friction"] for r in rows], float)
        if np.any(np.diff(self.mu) <= 0):
            raise ValueError("phi table: a friction appears twice")
        self.phi = np.array([r[f"phi_{kind}_deg"] for r in rows], float)
        tan = np.tan(np.radians(self.phi))
        # the inverse needs tan(phi) increasing in mu; a measured point below the one
        # before (scatter where phi saturates) is lifted to it
        self.tan = np.maximum.accumulate(tan)

    def with_kind(self, kind: str) -> "PhiTable":
        return PhiTable(self.rows, self.conditions, kind)

    # -- reading and writing
    def as_dict(self) -> dict:
        return {"kind": self.kind, "rows": self.rows, "conditions": self.conditions}

    def write(self, path) -> Path:
        from ..io import atomic_write_text, jsonable

        path = Path(path)
        atomic_write_text(path, json.dumps(jsonable(self.as_dict()), indent=2) + "\n")
        return path

    @classmethod
    def read(cls, path, kind: str | None = None) -> "PhiTable":
        """A table written by :meth:`write`; ValueError (one line) when it is not one."""
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
            rows, conditions = doc["rows"], doc.get("conditions", {})
            return cls(rows, conditions, kind or doc.get("kind", "peak"))
        except FileNotFoundError:
            raise ValueError(f"phi table {path}: no such file") from None
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"phi table {path}: not a table of tidem.stability.bulk "
                             f"({type(exc).__name__}: {exc})") from None

    # -- conversions
    @property
    def range(self) -> tuple[float, float]:
        return float(self.mu[0]), float(self.mu[-1])

    def tan_phi(self, mu) -> np.ndarray:
        """tan(phi(mu)), linear between the measured frictions."""
        mu = np.asarray(mu, float)
        lo, hi = self.range
        if np.any(mu < lo - 1e-12) or np.any(mu > hi + 1e-12):
            raise ValueError(f"phi table: friction {np.round(mu, 4).tolist()} is outside the "
                             f"measured range [{lo:g}, {hi:g}]")
        return np.interp(mu, self.mu, self.tan)

    def phi_deg(self, mu) -> np.ndarray:
        return np.degrees(np.arctan(self.tan_phi(mu)))

    def friction_for_tan(self, tan_phi: float) -> float:
        """The contact friction whose bulk angle has this tan (the smallest, on a
        flat stretch)."""
        if tan_phi < self.tan[0] - 1e-12 or tan_phi > self.tan[-1] + 1e-12:
            raise ValueError(f"phi table: a bulk angle of {math.degrees(math.atan(tan_phi)):.2f} "
                             f"deg is outside the measured {self.phi_range[0]:.2f}-"
                             f"{self.phi_range[1]:.2f} deg")
        k = int(np.searchsorted(self.tan, tan_phi, side="left"))
        if k == 0:
            return float(self.mu[0])
        t0, t1 = self.tan[k - 1], self.tan[k]
        w = 0.0 if t1 == t0 else (tan_phi - t0) / (t1 - t0)
        return float(self.mu[k - 1] + w * (self.mu[k] - self.mu[k - 1]))

    @property
    def phi_range(self) -> tuple[float, float]:
        return tuple(float(v) for v in np.degrees(np.arctan(self.tan[[0, -1]])))

    def friction_for_factor(self, mu: float, factor: float) -> float:
        """mu_F with tan(phi(mu_F)) = tan(phi(mu)) / F: the contact friction of
        the bulk strength reduction by ``factor``."""
        return self.friction_for_tan(float(self.tan_phi(mu)) / factor)

    def max_factor(self, mu: float) -> float:
        """The largest bulk reduction the table reaches from ``mu``:
        tan(phi(mu)) / tan(phi at its smallest friction)."""
        return float(self.tan_phi(mu)) / float(self.tan[0])

    def bulk_factor(self, mu: float, mu_reduced: float) -> float:
        """tan(phi(mu)) / tan(phi(mu_reduced)): the bulk strength reduction that
        going from ``mu`` to ``mu_reduced`` is."""
        return float(self.tan_phi(mu) / self.tan_phi(mu_reduced))
