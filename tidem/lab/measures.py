"""What a lab test measures: stresses, strains, packing state, fabric.

Sign convention of geomechanics: compression and contraction are positive.
2D quantities are per unit thickness (disks are unit-thickness cylinders), so a
2D "volume" is an area and a 2D "area" is a length.

Pure numpy functions of arrays, plus :func:`packing_state`, which reads a World
once (``World.contact_forces``) and returns every packing measure together.
"""

from __future__ import annotations

import math

import numpy as np

from ..generate.packing import void_ratio as _void_ratio
from ..generate.psd import particle_volume


# ------------------------------------------------------------------ strains
def engineering_strain(length, length0):
    """(L0 - L) / L0, compression positive."""
    return (np.asarray(length0, float) - np.asarray(length, float)) / np.asarray(length0, float)


def midpoint_strain(length, length0):
    """(L0 - L) / ((L0 + L) / 2): seed 001 eq. 6 (eq. 7 with the height, eq. 8 with
    the radius), sign turned to compression positive."""
    L, L0 = np.asarray(length, float), np.asarray(length0, float)
    return (L0 - L) / (0.5 * (L0 + L))


def volumetric_strain(volume, volume0):
    """(V0 - V) / V0, contraction positive."""
    return (float(volume0) - float(volume)) / float(volume0)


# ------------------------------------------------------------------ stresses
def wall_stress(force, area):
    """sigma = F / A_eff (seed 001 eq. 5), F the summed normal force of the
    particles on the wall (eq. 4)."""
    return np.asarray(force, float) / np.asarray(area, float)


def love_weber_stress(cf: dict, volume: float, dim: int, walls: bool = True) -> np.ndarray:
    """Average stress of the particles, sigma_ij = (1/V) sum_c f_i l_j (Love-Weber;
    Christoffersen et al. 1981), symmetric part, compression positive.

    ``cf`` is ``World.contact_forces()``: each particle-particle contact adds its
    force (i on j) times the branch vector (i to j).  With ``walls`` every
    particle-wall contact adds the wall's force on the particle times the vector
    from the centre to the contact point; the sum is then the average stress of
    the whole assembly inside the walls, which in equilibrium equals the stress
    the walls apply.  Without them the boundary layer (half a particle at each
    wall) is missing and the stress is low by about d / L."""
    s = np.einsum("ci,cj->ij", cf["force"], cf["branch"]) if len(cf["force"]) else np.zeros((dim, dim))
    if walls and len(cf.get("wall_force", ())):
        # a wall contact as a pair whose partner sits at the contact point: the force
        # the particle exerts on the wall times the vector from the centre to that point
        if "wall_centre" not in cf:
            raise ValueError("love_weber_stress: cf needs 'wall_centre' (the centres of the "
                             "particles touching walls), as packing_state adds it")
        s = s + np.einsum("ci,cj->ij", cf["wall_force"], cf["wall_point"] - cf["wall_centre"])
    s = s / float(volume)
    return 0.5 * (s + s.T)


def principal_stresses(sigma: np.ndarray) -> np.ndarray:
    """Eigenvalues, largest first."""
    return np.sort(np.linalg.eigvalsh(0.5 * (sigma + sigma.T)))[::-1]


def mean_stress(sigma1: float, sigma3: float, dim: int, sigma2: float | None = None) -> float:
    """p: (s1 + s3) / 2 in 2D, (s1 + s2 + s3) / 3 in 3D (s2 = s3 by default)."""
    if dim == 2:
        return 0.5 * (sigma1 + sigma3)
    return (sigma1 + (sigma3 if sigma2 is None else sigma2) + sigma3) / 3.0


def inertial_number(strain_rate: float, d_mean: float, density: float, p: float) -> float:
    """I = strain rate * d * sqrt(rho / p) (seed 003 §2.3; quasi-static if I << 1e-3)."""
    if not p > 0:
        return math.inf if strain_rate else 0.0
    return abs(strain_rate) * d_mean * math.sqrt(density / p)


# ------------------------------------------------------------------ packing
def contact_counts(cf: dict, n: int, walls: bool = False) -> np.ndarray:
    """Contacts of each particle (by id): particle-particle, plus walls if asked."""
    c = np.bincount(np.concatenate([cf["i"], cf["j"]]).astype(np.int64), minlength=n)[:n]
    if walls and "wall_particle" in cf:
        c = c + np.bincount(np.asarray(cf["wall_particle"], np.int64), minlength=n)[:n]
    return c


def coordination_number(counts) -> float:
    """CN = 2 C / Np."""
    counts = np.asarray(counts)
    return float(counts.sum()) / max(1, counts.size)


def effective_coordination_number(counts) -> float:
    """CN_eff = (2C - N1) / (Np - N1 - N0) (seed 003 eq. 9): rattlers (fewer than
    2 contacts) carry no stress; N0, N1 count particles with 0 and 1 contacts."""
    counts = np.asarray(counts)
    n0, n1 = int(np.sum(counts == 0)), int(np.sum(counts == 1))
    active = counts.size - n0 - n1
    return float(counts.sum() - n1) / active if active > 0 else 0.0


def porosity(radii, volume: float, dim: int) -> float:
    """n = 1 - V_s / V."""
    return 1.0 - float(particle_volume(radii, dim).sum()) / float(volume)


def effective_porosity(radii, counts, volume: float, dim: int) -> float:
    """n_eff = 1 - (V_s - V_f) / V (seed 003 eq. 10, as a fraction), V_f the
    volume of the rattlers (particles with fewer than 2 contacts)."""
    return effective_porosity_of(particle_volume(radii, dim), counts, volume)


def effective_porosity_of(volumes, counts, volume: float) -> float:
    """:func:`effective_porosity` of grains of ``volumes`` (clumps: their unions of pebbles)."""
    v = np.asarray(volumes, float)
    vf = float(v[np.asarray(counts) < 2].sum())
    return 1.0 - (float(v.sum()) - vf) / float(volume)


def void_ratio(porosity_value: float) -> float:
    """e = n / (1 - n)."""
    return _void_ratio(porosity_value)


def fabric_tensor(normals) -> np.ndarray:
    """phi_ij = <n_i n_j> over contacts (Satake 1982); trace 1."""
    n = np.asarray(normals, float)
    if len(n) == 0:
        return np.zeros((n.shape[1] if n.ndim == 2 else 2,) * 2)
    return np.einsum("ci,cj->ij", n, n) / len(n)


def fabric_anisotropy(phi: np.ndarray) -> float:
    """2D: a = 2 (phi_1 - phi_2), the anisotropy of E(theta) = (1 + a cos 2(theta -
    theta_a)) / 2 pi (Rothenburg & Bathurst 1989).  3D: phi_1 - phi_3, the spread
    of the principal fabric values."""
    ev = np.sort(np.linalg.eigvalsh(phi))[::-1]
    return 2.0 * (ev[0] - ev[-1]) if len(ev) == 2 else float(ev[0] - ev[-1])


# ------------------------------------------------------------------ grains (particles, clumps)
def grains(world) -> dict:
    """The grains of a World: every rigid clump and every free particle is one.

    ``of``: grain index of each particle (by id): clump c is grain c, the free
    particles follow in id order; ``centre`` (G, dim): centres of mass; ``volume``
    (G,): a clump's is the volume of its union of pebbles (its mass over its
    material's density), a particle's its own; ``mass`` (G,); ``n`` = G."""
    n_clumps = getattr(world, "n_clumps", 0)
    r, m = world.radii, world.masses
    if n_clumps == 0:
        return {"of": np.arange(world.n), "centre": world.positions,
                "volume": particle_volume(r, world.dim), "mass": m, "n": world.n}
    body = world.clump_of
    free = np.flatnonzero(body < 0)
    of = body.astype(np.int64).copy()
    of[free] = n_clumps + np.arange(len(free))
    # each clump's density: its first pebble's material (add_clumps gives all one)
    first = np.zeros(n_clumps, np.int64)
    pebbles = np.flatnonzero(body >= 0)
    first[body[pebbles]] = pebbles
    rho = np.array([mt["density"] for mt in world.materials])[world.materials_of[first]]
    mass_c = world.clump_masses
    return {"of": of, "centre": np.vstack([world.clump_positions, world.positions[free]]),
            "volume": np.concatenate([mass_c / rho, particle_volume(r[free], world.dim)]),
            "mass": np.concatenate([mass_c, m[free]]), "n": n_clumps + len(free)}


def solid_volume_of(world) -> float:
    """Volume (2D: area) of the solid: clumps' unions of pebbles counted once."""
    return float(grains(world)["volume"].sum())


def grain_scales(world) -> tuple[float, float]:
    """Mean grain diameter (a clump's: that of the sphere, 2D disk, of its
    volume) and grain density: the d and rho of the inertial number."""
    g = grains(world)
    v = g["volume"]
    d = 2.0 * (v / math.pi) ** 0.5 if world.dim == 2 else (6.0 * v / math.pi) ** (1.0 / 3.0)
    return float(np.mean(d)), float(g["mass"].sum() / v.sum())


def grain_contacts(cf: dict, g: dict) -> dict:
    """The contacts of ``cf`` seen by rigid grains (``g`` = :func:`grains`).

    A pair of pebbles of two clumps exerts its force on the clumps, so the
    branch vector of the Love-Weber stress is from clump centre to clump centre
    (the force on clump j at the contact point x_c, and its opposite on clump i,
    add f (x) (x_c - X_j) - f (x) (x_c - X_i) = -f (x) (X_j - X_i): the stress of
    rigid bodies, Christoffersen et al. 1981, sums over bodies; pebble centres
    would leave out the forces that hold a clump's pebbles together).  A wall
    contact's arm is from the grain's centre.  Returns a copy of ``cf`` with
    ``branch`` and ``wall_centre`` of the grains, and ``gi``, ``gj``,
    ``wall_grain`` (grain indices)."""
    of, centre = g["of"], g["centre"]
    out = dict(cf)
    gi, gj = of[np.asarray(cf["i"], np.int64)], of[np.asarray(cf["j"], np.int64)]
    out.update(gi=gi, gj=gj, branch=centre[gj] - centre[gi])
    if "wall_particle" in cf:
        wg = of[np.asarray(cf["wall_particle"], np.int64)]
        out.update(wall_grain=wg, wall_centre=centre[wg])
    return out


def grain_contact_counts(gi, gj, n: int) -> np.ndarray:
    """Contacts of each grain: the number of other grains it touches (two clumps
    touching at several pebble pairs count once)."""
    if len(gi) == 0:
        return np.zeros(n, np.int64)
    pairs = np.unique(np.sort(np.stack([gi, gj], 1), axis=1), axis=0)
    return np.bincount(pairs.ravel(), minlength=n)[:n]


# ------------------------------------------------------------------ all at once
def unbalanced_force_ratio(cf: dict, n: int, dim: int) -> float:
    """Mean magnitude of the net contact force on a particle over the mean contact
    force (pairs, and walls where ``cf`` has them): 0 in static equilibrium
    (PFC's mean unbalanced force ratio; YADE's ``unbalancedForce``)."""
    f = cf["force"]
    net = np.zeros((n, dim))
    np.add.at(net, cf["j"], f)
    np.add.at(net, cf["i"], -f)
    forces = [np.linalg.norm(f, axis=1)]
    if len(cf.get("wall_force", ())):
        np.add.at(net, cf["wall_particle"], -cf["wall_force"])
        forces.append(np.linalg.norm(cf["wall_force"], axis=1))
    mean_contact = np.concatenate(forces).mean() if sum(map(len, forces)) else 0.0
    return float(np.linalg.norm(net, axis=1).mean() / mean_contact) if mean_contact > 0 \
        else math.inf


def packing_state(world, volume: float, cf: dict | None = None) -> dict:
    """Every packing measure of a World inside ``volume`` (the specimen's):
    coordination (CN, CN_eff), porosity (n, n_eff, e), fabric, the Love-Weber
    stress (complete, and from internal contacts only), from one read of the
    contact forces.  Every measure is of grains (:func:`grains`): with clumps,
    counts of touching grains, clump volumes, branch vectors between clump
    centres (:func:`grain_contacts`); ``counts`` is per grain."""
    dim = world.dim
    cf = world.contact_forces() if cf is None else cf
    g = grains(world)
    if getattr(world, "n_clumps", 0):
        cf = grain_contacts(cf, g)
        counts = grain_contact_counts(cf["gi"], cf["gj"], g["n"])
    else:   # keep the contact's own branch (a periodic image's included)
        if "wall_centre" not in cf and "wall_particle" in cf:
            cf["wall_centre"] = g["centre"][np.asarray(cf["wall_particle"], np.int64)]
        counts = contact_counts(cf, world.n)
    v = g["volume"]
    n = 1.0 - float(v.sum()) / float(volume)
    phi = fabric_tensor(cf["normal"]) if len(cf["normal"]) else np.zeros((dim, dim))
    return {"contacts": int(len(cf["i"])), "grain_contacts": int(counts.sum() // 2),
            "CN": coordination_number(counts), "CN_eff": effective_coordination_number(counts),
            "porosity": n, "void_ratio": void_ratio(n),
            "porosity_eff": effective_porosity_of(v, counts, volume),
            "fabric": phi, "fabric_anisotropy": fabric_anisotropy(phi) if len(cf["normal"]) else 0.0,
            "love_weber": love_weber_stress(cf, volume, dim, walls=True),
            "love_weber_internal": love_weber_stress(cf, volume, dim, walls=False),
            "counts": counts}
