"""Where a gap lies: named features of each curve, and the strain ranges the residual sits in.

Features of a monotonic compression curve (q and eps_v against eps1), by the fits of
:mod:`tidem.calibrate.fits` where one exists: the secant modulus E50, the peak deviator,
the axial strain at the peak, the residual deviator (mean of the last tenth of the
curve), the softening 1 - q_res / q_peak, the maximum dilatancy angle (2D or 3D, one
expression: :func:`tidem.calibrate.fits.dilatancy_angle`) and the final volumetric
strain.  Gaps are normalised so that they compare: relative to the measured value
(angles: to the measured angle, at least 5 degrees; softening and strains: to the largest
of the measured value and a floor), signed simulated minus measured.

:func:`residual_location` splits the pointwise scaled residual (:class:`LoadSteps`) of
each curve into strain ranges read off the measured curve: pre-peak stiffness (up to
half the peak deviator), peak (to 1.5 times the strain at the peak), residual (beyond),
and the volumetric strain over the whole curve (dilatancy); each range's share of the
total squared residual says where the mismatch concentrates.
"""

from __future__ import annotations

import numpy as np

from ..calibrate import fits

__all__ = ["FEATURES", "curve_features", "feature_gaps", "residual_location", "RANGES"]

FEATURES = ("E50", "q_peak", "eps_peak", "q_residual", "softening", "psi_deg", "eps_v_end")
_FLOORS = {"softening": 0.05, "psi_deg": 5.0, "eps_v_end": 0.002, "eps_peak": 0.002}
RANGES = ("pre-peak stiffness", "peak", "residual", "dilatancy")


def curve_features(eps1, q, eps_v=None, dim: int = 2) -> dict:
    """The named features of one curve (those that cannot be read are NaN)."""
    e1, q = np.asarray(eps1, float), np.asarray(q, float)
    k = int(np.argmax(q))
    tail = q[int(0.9 * q.size):]
    out = {"q_peak": float(q[k]), "eps_peak": float(e1[k]), "q_residual": float(np.mean(tail))}
    out["softening"] = 1.0 - out["q_residual"] / out["q_peak"]
    try:
        out["E50"] = float(fits.secant_modulus_e50(e1, q)["E50"])
    except ValueError:
        out["E50"] = float("nan")
    out["psi_deg"] = out["eps_v_end"] = float("nan")
    if eps_v is not None:
        ev = np.asarray(eps_v, float)
        out["eps_v_end"] = float(ev[-1])
        try:
            out["psi_deg"] = float(fits.dilatancy_angle(e1, ev, dim=dim)["psi_deg"])
        except ValueError:
            pass
    return out


def feature_gaps(measured: dict, simulated: dict) -> dict:
    """(simulated - measured) / max(|measured|, floor) per feature."""
    out = {}
    for name in FEATURES:
        m, s = measured.get(name, np.nan), simulated.get(name, np.nan)
        scale = max(abs(m), _FLOORS.get(name, 0.0))
        out[name] = float((s - m) / scale) if np.isfinite(m) and np.isfinite(s) and scale > 0 else float("nan")
    return out


def _ranges_of(curve, strains: np.ndarray) -> np.ndarray:
    f = curve_features(curve.eps1, curve.q)
    q, e1 = np.asarray(curve.q, float), np.asarray(curve.eps1, float)
    k = int(np.argmax(q))
    rising = np.nonzero(q[:k + 1] >= 0.5 * f["q_peak"])[0]
    eps50 = float(e1[rising[0]]) if rising.size else f["eps_peak"]
    label = np.where(strains <= eps50, 0, np.where(strains <= 1.5 * f["eps_peak"], 1, 2))
    return label


def residual_location(steps, response) -> list[dict]:
    """Per curve: the RMS of the scaled residual and each range's share of the squared
    residual of all curves (``share``) and of its own curve (``share_in_curve``)."""
    r = steps.residuals(response)
    total = float(r @ r) or 1.0
    out, k = [], 0
    for c, strains in zip(steps.curves, steps.strains):
        label = _ranges_of(c, strains)
        row = {"sigma3": c.sigma3, "ranges": {}}
        own = 0.0
        for t in steps.targets:
            part = r[k:k + steps.n]
            k += steps.n
            if t == "q":
                for j, name in enumerate(RANGES[:3]):
                    row["ranges"][name] = float(part[label == j] @ part[label == j])
            else:
                row["ranges"]["dilatancy"] = float(part @ part)
            own += float(part @ part)
        row["rms"] = float(np.sqrt(own / (steps.n * len(steps.targets))))
        row["share_in_curve"] = {n: v / (own or 1.0) for n, v in row["ranges"].items()}
        row["share"] = {n: v / total for n, v in row["ranges"].items()}
        del row["ranges"]
        out.append(row)
    return out
