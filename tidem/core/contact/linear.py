"""Linear contact law, as PFC users know it.

Normal: ``Fn = kn Un`` (seed 000 eq. 1) plus a normal viscous dashpot
``c = 2 zeta sqrt(m* kn)``; shear: incremental ``dFs = -ks dUs`` (seed 000 eq. 2),
the stored shear force rotated onto the current tangent plane each step and capped
by ``mu kn Un`` (the elastic normal force, PFC's slip model).  The net normal force
may turn tensile while the dashpot dominates at separation (as in LAMMPS/LIGGGHTS);
this is what the closed-form restitution ``exp(-zeta pi / sqrt(1 - zeta^2))`` assumes.

Stiffness per contact: ``contact`` mode uses kn, ks directly (harmonic mean for two
materials); ``series`` (PFC ball stiffness) is resolved on the host to contact
values ``kA kB / (kA + kB)``; ``modulus`` computes ``kn = pi R^2 E* / (R1 + R2)``
with R the smaller radius (seed 003 eq. 1) and ``ks = kn / k*``.

A law is: declared per-pair parameters, a history layout (here the shear force on
the owner particle, ``dim`` components), and one ``ti.func`` used unchanged for
particle-particle and particle-wall contacts (wall: ``rj = 0``).
"""

import math

import numpy as np
import taichi as ti

MODE_STIFFNESS = 0
MODE_MODULUS = 1

# columns of the per-pair parameter table
C_MODE, C_KN, C_KS, C_MU, C_ZETA, C_CN = range(6)   # C_CN: 2 zeta sqrt(kn), stiffness mode
NCOLS = 6


def damping_ratio_from_restitution(e: float) -> float:
    """Critical-damping ratio of a linear spring-dashpot giving restitution ``e``."""
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution {e} must be in (0, 1]")
    if e == 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(le * le + math.pi * math.pi)


def restitution_from_damping_ratio(zeta: float) -> float:
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))


def pair_table(materials: list[dict]) -> np.ndarray:
    """Per material pair parameters ``[nmat, nmat, NCOLS]`` from material dicts.

    Each material: ``stiffness`` in {contact, series, modulus}, ``kn``, ``ks`` (or
    ``modulus``, ``stiffness_ratio``), ``friction``, ``damping_ratio``.
    """
    n = len(materials)
    tab = np.zeros((n, n, NCOLS))
    for a, ma in enumerate(materials):
        for b, mb in enumerate(materials):
            modes = {ma["stiffness"], mb["stiffness"]}
            if "modulus" in modes:
                if modes != {"modulus"}:
                    raise ValueError(f"materials {ma['name']!r} and {mb['name']!r} mix 'modulus' "
                                     "with another stiffness mode")
                tab[a, b, C_MODE] = MODE_MODULUS
                tab[a, b, C_KN] = _harmonic(ma["modulus"], mb["modulus"])
                tab[a, b, C_KS] = 0.5 * (ma["stiffness_ratio"] + mb["stiffness_ratio"])
            elif "series" in modes:
                tab[a, b, C_KN] = ma["kn"] * mb["kn"] / (ma["kn"] + mb["kn"])
                tab[a, b, C_KS] = ma["ks"] * mb["ks"] / (ma["ks"] + mb["ks"])
            else:
                tab[a, b, C_KN] = _harmonic(ma["kn"], mb["kn"])
                tab[a, b, C_KS] = _harmonic(ma["ks"], mb["ks"])
            tab[a, b, C_MU] = min(ma["friction"], mb["friction"])  # PFC: the smaller one
            tab[a, b, C_ZETA] = 0.5 * (ma["damping_ratio"] + mb["damping_ratio"])
            if tab[a, b, C_MODE] == MODE_STIFFNESS:
                tab[a, b, C_CN] = 2.0 * tab[a, b, C_ZETA] * math.sqrt(tab[a, b, C_KN])
    return tab


def _harmonic(a: float, b: float) -> float:
    return 2.0 * a * b / (a + b)


def max_normal_stiffness(tab: np.ndarray, r_max: float) -> tuple[float, float]:
    """Largest kn and ks any contact can have (modulus mode: equal spheres of r_max,
    or a sphere of r_max on a wall: kn = pi r E*)."""
    kn = np.where(tab[..., C_MODE] == MODE_MODULUS, math.pi * r_max * tab[..., C_KN], tab[..., C_KN])
    ks = np.where(tab[..., C_MODE] == MODE_MODULUS, kn / np.maximum(tab[..., C_KS], 1e-300),
                  tab[..., C_KS])
    return float(kn.max()), float(ks.max())


def contact_stiffness_np(tab: np.ndarray, mi, mj, ri, rj):
    """Per-contact kn, ks (numpy, vectorised) as the kernels compute them; rj = 0
    for a wall."""
    prm = tab[mi, mj]
    kn, ks = prm[..., C_KN].copy(), prm[..., C_KS].copy()
    mod = prm[..., C_MODE] == MODE_MODULUS
    if np.any(mod):
        rmin = np.where(rj > 0.0, np.minimum(ri, rj), ri)
        kmod = math.pi * rmin * rmin * prm[..., C_KN] / (ri + rj)
        kn = np.where(mod, kmod, kn)
        ks = np.where(mod, kmod / np.maximum(prm[..., C_KS], 1e-300), ks)
    return kn, ks


@ti.func
def onto_plane(h, n):
    """A stored tangential vector (shear force, rolling moment) rotated onto the
    current tangent plane of normal n, keeping its size."""
    hn = h.dot(n)
    ht = h - hn * n
    # restore |h|: sqrt(1 + hn^2/|ht|^2) to first order (the contact turns little
    # in a step); branch-free, and exact when h = 0
    return ht * (1.0 + 0.5 * hn * hn / (ht.dot(ht) + 1e-300))


@ti.func
def capped_spring(old, trial, cap, k):
    """An incremental spring of stiffness ``k`` (the shear force, the rolling moment)
    after its trial update, limited to ``|value| <= cap`` (Coulomb slip, seed 000
    eq. 2; rolling slip, seed 003 eq. 2).  Returns the value and the slip work of
    the step: the mean of old and new value times the slip (trial - value) / k."""
    t2 = trial.dot(trial)
    value = trial
    work = 0.0
    if t2 > cap * cap:
        value = trial * (cap / ti.sqrt(t2))
        work = 0.5 * (old + value).dot(trial - value) / k
    return value, work


@ti.data_oriented
class LinearLaw:
    name = "linear"
    has_moment = False      # the engine adds a law's moment only where this is True
    pair_table = staticmethod(pair_table)

    @staticmethod
    def max_rolling_stiffness(tab: np.ndarray, r_max: float) -> float:
        """Largest rolling stiffness a contact can have, for the time step (none here)."""
        return 0.0

    @staticmethod
    def history_size(dim: int, track_energy: bool) -> int:
        """Shear force on the owner (dim); with energy tracking also the last step's
        dashpot force, whose work is only known once the next step's velocity is."""
        return dim + (1 if track_energy else 0)

    @staticmethod
    def stored_force_np(tab, mi, mj, ri, rj, delta, n, h):
        """Elastic contact force on the owner particle from the stored state
        (numpy, for analysis such as the Love-Weber stress; no dashpot part)."""
        dim = n.shape[-1]
        kn, _ = contact_stiffness_np(tab, mi, mj, ri, rj)
        return -(kn * delta)[..., None] * n + h[..., :dim]

    def update_table(self, table: np.ndarray):
        """New per-pair parameters without recompiling (e.g. friction switched
        off during sample preparation)."""
        if table.shape[:2] != (self.nmat, self.nmat) or table.shape[-1] != self.table.n:
            raise ValueError("the number of materials changed; the law must be rebuilt")
        self.table.from_numpy(table)

    def __init__(self, dim: int, dtype, table: np.ndarray, track_energy: bool = False):
        self.dim, self.dtype = dim, dtype
        self.adim = 1 if dim == 2 else 3
        self.track_energy = bool(track_energy)
        self.hist_size = self.history_size(dim, track_energy)
        nmat = table.shape[0]
        self.nmat = nmat
        self.uses_modulus = bool(np.any(table[..., C_MODE] == MODE_MODULUS))
        self.table = ti.Vector.field(table.shape[-1], dtype)
        fb = ti.FieldsBuilder()
        fb.dense(ti.ij, (nmat, nmat)).place(self.table)
        self._tree = fb.finalize()
        self.table.from_numpy(table)

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @ti.func
    def _stiffness_any(self, prm, ri, rj):
        """Per-contact stiffness when some material uses the modulus mode."""
        kn = prm[C_KN]
        ks = prm[C_KS]
        if prm[C_MODE] == MODE_MODULUS:
            rmin = ri
            if rj > 0.0:   # rj = 0: a wall, R1 + R2 -> R1
                rmin = ti.min(ri, rj)
            kn = 3.141592653589793 * rmin * rmin * prm[C_KN] / (ri + rj)
            ks = kn / prm[C_KS]
        return kn, ks

    @ti.func
    def shear(self, h):
        return ti.Vector([h[k] for k in ti.static(range(self.dim))])

    @ti.func
    def pack(self, ft, fd):
        if ti.static(self.track_energy):
            return ti.Vector([ft[k] for k in ti.static(range(self.dim))] + [fd])
        else:
            return ft

    @ti.func
    def swap_history(self, h):
        """History seen from the other particle of the pair: the shear force
        reverses, the dashpot force (a pair scalar) does not."""
        out = -h
        if ti.static(self.track_energy):
            out[self.dim] = h[self.dim]
        return out

    @ti.func
    def separation_dissipation(self, h, vn, dt):
        """Dashpot work of a contact's last step, booked when the pair has separated."""
        e = 0.0
        if ti.static(self.track_energy):
            e = 0.5 * h[self.dim] * vn * dt
        return e

    @ti.func
    def normal_shear(self, prm, ri, rj, m_eff, delta, n, vrel, dt, h):
        """The linear law's normal and shear parts (shared by the laws built on it).
        Returns the force on i, the new shear force, the elastic normal force, the
        shear stiffness, the dashpot force, and the slip and dashpot energies."""
        kn = prm[C_KN]
        ks = prm[C_KS]
        cn = prm[C_CN] * ti.sqrt(m_eff)
        if ti.static(self.uses_modulus):
            kn, ks = self._stiffness_any(prm, ri, rj)
            cn = 2.0 * prm[C_ZETA] * ti.sqrt(m_eff * kn)
        vn = vrel.dot(n)
        vt = vrel - vn * n
        fn_el = kn * delta
        fn = fn_el - cn * vn
        ht = onto_plane(self.shear(h), n)
        ft_trial = ht + ks * dt * vt
        ft, e_slip = capped_spring(ht, ft_trial, prm[C_MU] * fn_el, ks)
        # leapfrog: the kinetic energy changes by F(k) . (v(k-1/2) + v(k+1/2))/2 dt, so
        # the dashpot force of step k is booked half now and half at the next step,
        # from the stored force (second order; cn vn^2 dt alone is first order)
        e_damp = 0.0
        if ti.static(self.track_energy):
            e_damp = 0.5 * (cn * vn * vn + h[self.dim] * vn) * dt
        return -fn * n + ft, ft, fn_el, ks, cn * vn, e_slip, e_damp

    @ti.func
    def force(self, mi, mj, ri, rj, m_eff, delta, n, vrel, wrel, dt, h):
        """Force on particle i at a contact with j (n points from i to j, vrel is the
        velocity of j's contact point relative to i's, wrel = w_j - w_i).  Returns
        the force, the moment on i (none here: ``has_moment`` is False, so the
        engine compiles it out), the new history, and the energy dissipated by
        slip, by the dashpot and by rolling slip this step."""
        prm = self.table[mi, mj]
        F, ft, fn_el, ks, fd, e_slip, e_damp = self.normal_shear(prm, ri, rj, m_eff, delta, n,
                                                                 vrel, dt, h)
        return F, ti.Vector.zero(self.dtype, self.adim), self.pack(ft, fd), e_slip, e_damp, 0.0

    @ti.func
    def stiffness(self, prm, ri, rj):
        kn = prm[C_KN]
        ks = prm[C_KS]
        if ti.static(self.uses_modulus):
            kn, ks = self._stiffness_any(prm, ri, rj)
        return kn, ks

    @ti.func
    def strain_energy(self, mi, mj, ri, rj, delta, h):
        kn, ks = self.stiffness(self.table[mi, mj], ri, rj)
        hs = self.shear(h)
        return 0.5 * kn * delta * delta + 0.5 * hs.dot(hs) / ks
