"""The cheap screen of the gap diagnosis (``diagnosis.fitter: screen``), for DEM simulators.

A refit of the base parameters per effect by calibration costs tens of DEM runs per
effect and dataset.  The screen (issue 7: "the sensitivity of the features to each effect
at the calibrated base, compared with the residual") costs a few shared points instead:

* at the reference u = 1 (the base parameters' ``initial`` values, normalised
  u = x / x_initial as in seed 000 eq. 4-5) the simulated load-step response R0, and
  the forward-difference sensitivities J = dR / du with the step ``fd_step`` (a 10 %
  step, not smaller: a small DEM sample's response is chaotic in its parameters,
  docs/calibration.md, and a smaller difference measures that scatter, not the trend);
* along each effect's dose axis, at u = 1, the response at the doses ``Effect.scan``,
  interpolated linearly in the dose between them and the neutral dose (R0);
* the first-order model R(u, d) = R_e(d) + J (u - 1) (the base sensitivities taken as
  independent of the dose) is fitted to the calibration curves: for each dose on a fine
  grid a bounded linear least squares in u (inside the bounds and a trust region
  |u - 1| <= ``trust``), the dose with the smallest calibration RMS kept.

These points depend on the parameters only, not on the data: every dataset diagnosed
with one lab case and point cache shares them, and they are simulated on the
calibration part only (the held-out curves never enter a fit).  The fitted points are
then simulated (judged on the held-out curves by the simulator itself, not by the
linear model).  Where the response is not smooth in the dose (a DEM sample's breakage
comes in discrete events; each grain size is a new packing) the interpolated optimum
can be far off: :meth:`Screen.candidates` adds the scan doses themselves (their own
simulated response, no interpolation, the base refitted by the same J), and the
diagnosis simulates the best few of them and keeps the one that fits the calibration
curves best (a search in the dose on the simulator, ``diagnosis.search``).  The base
and the leading effect can also be refined by chord steps: the residual of the
simulated point corrected with the same J (a Gauss-Newton step with a frozen Jacobian),
simulated again, the better point by calibration RMS kept.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Screen"]


def _lsq(A, b, lo, hi):
    from scipy.optimize import lsq_linear

    return lsq_linear(A, b, bounds=(lo, hi), method="bvls").x if A.shape[1] else np.zeros(0)


class Screen:
    """The shared points and the linear fits of one diagnosis (``steps`` by part,
    ``evaluate`` by part: the point-cached simulators)."""

    def __init__(self, steps, evaluate, base_params, effects, fd_step=0.1, trust=0.3, grid=41, log=None):
        # the linear model is fitted to the calibration curves only: its points need no other part
        steps = {"calibration": steps["calibration"]}
        self.steps, self.evaluate, self.params, self.effects = steps, evaluate, base_params, effects
        self.h, self.trust, self.grid = float(fd_step), float(trust), int(grid)
        self.log = log or (lambda message: None)
        self.x0 = np.array([p.initial for p in base_params], float)
        self.names = [p.name for p in base_params]
        lo = np.array([p.lower if p.lower is not None else -np.inf for p in base_params]) / self.x0
        hi = np.array([p.upper if p.upper is not None else np.inf for p in base_params]) / self.x0
        self.lo, self.hi = np.maximum(lo, 1 - self.trust), np.minimum(hi, 1 + self.trust)
        self.R0 = self.response(np.ones(len(self.x0)))
        self.J = {part: np.zeros((len(r), len(self.x0))) for part, r in self.R0.items()}
        for i in range(len(self.x0)):
            u = np.ones(len(self.x0))
            u[i] += self.h
            Ri = self.response(u)
            for part in self.J:
                self.J[part][:, i] = (Ri[part] - self.R0[part]) / self.h
        self.axes = {}
        for e in effects:
            doses = [e.neutral] + sorted(float(d) for d in e.scan)
            self.axes[e.name] = (np.array(doses), [self.R0] + [self.response(np.ones(len(self.x0)), e, d)
                                                               for d in doses[1:]])
        self.log(f"screen: {self.points} shared points (reference, {len(self.x0)} sensitivities, "
                 + ", ".join(f"{len(a[0]) - 1} doses of {n}" for n, a in self.axes.items()) + ")")

    @property
    def points(self) -> int:
        return 1 + len(self.x0) + sum(len(a[0]) - 1 for a in self.axes.values())

    def values(self, u, effect=None, dose=None) -> dict:
        v = dict(zip(self.names, map(float, np.asarray(u) * self.x0)))
        if effect is not None:
            v[effect.parameter] = float(dose)
        return v

    def response(self, u, effect=None, dose=None) -> dict:
        values = self.values(u, effect, dose)
        return {part: s.response(self.evaluate[part](values)) for part, s in self.steps.items()}

    def _along(self, effect, dose) -> dict:
        doses, responses = self.axes[effect.name]
        k = int(np.clip(np.searchsorted(doses, dose) - 1, 0, len(doses) - 2))
        t = (dose - doses[k]) / (doses[k + 1] - doses[k])
        return {part: (1 - t) * responses[k][part] + t * responses[k + 1][part] for part in self.R0}

    def _solve(self, R, u_at=None):
        """u minimising the calibration RMS of R + J (u - u_at) (bounded, trust region)."""
        s = self.steps["calibration"]
        u_at = np.ones(len(self.x0)) if u_at is None else np.asarray(u_at, float)
        A = self.J["calibration"] / s.scales[:, None]
        b = -s.residuals(R["calibration"]) + A @ u_at
        u = _lsq(A, b, self.lo, self.hi)
        predicted = {part: R[part] + self.J[part] @ (u - u_at) for part in R}
        return u, {part: self.steps[part].objective(r) for part, r in predicted.items()}

    def fit_base(self) -> dict:
        u, rms = self._solve(self.R0)
        return {"values": self.values(u), "u": u, "predicted": rms}

    def fit_effect(self, effect) -> dict:
        doses = self.axes[effect.name][0]
        best = None
        for d in np.linspace(doses[0], doses[-1], self.grid):
            u, rms = self._solve(self._along(effect, d))
            if best is None or rms["calibration"] < best["predicted"]["calibration"]:
                best = {"values": self.values(u, effect, d), "u": u, "dose": float(d), "predicted": rms}
        return best

    def candidates(self, effect, search: int = 1) -> list[dict]:
        """The ``search`` best fits of ``effect`` by the linear model's calibration RMS:
        the interpolated optimum (:meth:`fit_effect`) and the fits at the scan doses,
        each on the dose's own simulated response (duplicate doses dropped)."""
        fits = [self.fit_effect(effect)]
        doses, responses = self.axes[effect.name]
        for d, R in zip(doses[1:], responses[1:]):
            u, rms = self._solve(R)
            fits.append({"values": self.values(u, effect, d), "u": u, "dose": float(d), "predicted": rms})
        out = []
        for f in sorted(fits, key=lambda f: f["predicted"]["calibration"]):
            if not any(np.isclose(f["dose"], g["dose"], rtol=1e-9, atol=0.0) for g in out):
                out.append(f)
        return out[:max(int(search), 1)]

    def chord(self, values: dict, effect=None) -> dict:
        """One Gauss-Newton step from a simulated point with the reference's J."""
        u = np.array([values[n] for n in self.names]) / self.x0
        dose = values.get(effect.parameter) if effect is not None else None
        R = self.response(u, effect, dose)
        u2, _ = self._solve(R, u_at=u)
        return self.values(u2, effect, dose)
