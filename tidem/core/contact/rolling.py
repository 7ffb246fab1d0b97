"""Rolling-resistance linear contact law (PFC's ``rrlinear``).

The linear law's normal and shear parts unchanged, plus a rolling moment after
Ai et al. (2011) and Wensrich & Katterfeld (2012), seed 003 eq. 2:

    M(t + dt) = M(t) - k_r d(theta_b),   |M| <= mu_r R_eff Fn,

with ``d(theta_b)`` the relative bend rotation in the step (3D: the part of the
relative angular velocity normal to n, times dt; 2D: the scalar), ``R_eff =
R1 R2 / (R1 + R2)`` (a wall: R1), ``Fn`` the elastic normal force and, as in PFC,
``k_r = ks R_eff^2`` unless a rolling stiffness is given.  The stored moment is
rotated onto the current tangent plane each step like the shear force.

History: the linear law's (shear force, dashpot force) followed by the rolling
moment on the owner (angular dimension components); it reverses with the shear
force when seen from the other particle, so the linear ``swap_history`` holds.
"""

import numpy as np
import taichi as ti

from .linear import (LinearLaw, capped_spring, max_normal_stiffness, onto_plane,
                     pair_table as linear_pair_table)

# columns after the linear law's: rolling friction mu_r, rolling stiffness (0: PFC default)
C_MUR, C_KR = 6, 7


def rolling_pair_table(materials: list[dict]) -> np.ndarray:
    """The linear table plus mu_r (the smaller of the two, like friction) and k_r
    (harmonic mean where both materials give one, else 0 = ks R_eff^2)."""
    lin = linear_pair_table(materials)
    n = len(materials)
    extra = np.zeros((n, n, 2))
    for a, ma in enumerate(materials):
        for b, mb in enumerate(materials):
            extra[a, b, 0] = min(ma.get("rolling_friction", 0.0), mb.get("rolling_friction", 0.0))
            ka, kb = ma.get("rolling_stiffness"), mb.get("rolling_stiffness")
            if ka and kb:
                extra[a, b, 1] = 2.0 * ka * kb / (ka + kb)
    return np.concatenate([lin, extra], axis=-1)


@ti.data_oriented
class RollingLaw(LinearLaw):
    name = "rolling"
    has_moment = True
    pair_table = staticmethod(rolling_pair_table)

    @staticmethod
    def max_rolling_stiffness(tab: np.ndarray, r_max: float) -> float:
        """Largest k_r of the pairs whose rolling friction is on (with mu_r = 0 the
        spring never holds a moment): the given one, else ks r_max^2 (a wall)."""
        _, ks = max_normal_stiffness(tab, r_max)
        kr = np.where(tab[..., C_KR] > 0, tab[..., C_KR], ks * r_max * r_max)
        on = tab[..., C_MUR] > 0
        return float(kr[on].max()) if np.any(on) else 0.0

    @staticmethod
    def history_size(dim: int, track_energy: bool) -> int:
        return LinearLaw.history_size(dim, track_energy) + (1 if dim == 2 else 3)

    @ti.func
    def rolling(self, h):
        o = ti.static(LinearLaw.history_size(self.dim, self.track_energy))
        return ti.Vector([h[o + k] for k in ti.static(range(self.adim))])

    @ti.func
    def rolling_stiffness(self, prm, ks, ri, rj):
        r_eff = ri
        if rj > 0.0:   # rj = 0: a wall
            r_eff = ri * rj / (ri + rj)
        kr = prm[C_KR]
        if kr <= 0.0:
            kr = ks * r_eff * r_eff      # PFC default
        return kr, r_eff

    @ti.func
    def rolling_moment(self, prm, ks, ri, rj, fn_el, n, wrel, dt, h):
        """New rolling moment on i and the rolling slip work of the step (seed 003 eq. 2)."""
        kr, r_eff = self.rolling_stiffness(prm, ks, ri, rj)
        m_old = self.rolling(h)
        w_bend = wrel
        if ti.static(self.dim == 3):
            m_old = onto_plane(m_old, n)
            w_bend = wrel - wrel.dot(n) * n
        return capped_spring(m_old, m_old + kr * dt * w_bend, prm[C_MUR] * r_eff * fn_el, kr)

    @ti.func
    def force(self, mi, mj, ri, rj, m_eff, delta, n, vrel, wrel, dt, h):
        """As the linear law, plus the rolling moment on i (seed 003 eq. 2); wrel is
        w_j - w_i, so the moment opposes i's rotation relative to j."""
        prm = self.table[mi, mj]
        F, ft, fn_el, ks, fd, e_slip, e_damp = self.normal_shear(prm, ri, rj, m_eff, delta, n,
                                                                 vrel, dt, h)
        m = ti.Vector.zero(self.dtype, self.adim)
        e_roll = 0.0
        if prm[C_MUR] > 0.0:   # off (e.g. during sample preparation): the linear law exactly
            m, e_roll = self.rolling_moment(prm, ks, ri, rj, fn_el, n, wrel, dt, h)
        lin = self.pack(ft, fd)
        hn = ti.Vector([lin[k] for k in ti.static(range(lin.n))]
                       + [m[k] for k in ti.static(range(self.adim))])
        return F, m, hn, e_slip, e_damp, e_roll

    @ti.func
    def strain_energy(self, mi, mj, ri, rj, delta, h):
        prm = self.table[mi, mj]
        kn, ks = self.stiffness(prm, ri, rj)
        kr, r_eff = self.rolling_stiffness(prm, ks, ri, rj)
        hs = self.shear(h)
        m = self.rolling(h)
        return 0.5 * kn * delta * delta + 0.5 * hs.dot(hs) / ks + 0.5 * m.dot(m) / kr
