"""Wall geometry: the contact of a particle with a plane, a facet or a cylinder.

Every function returns the overlap (positive when touching), the unit normal from
the particle centre towards the wall, and the wall's velocity at the contact, so
that one contact law serves particle-particle and particle-wall contacts alike.
"""

import numpy as np
import taichi as ti

from .state import CYLINDER, FACET, PLANE


@ti.func
def wall_contact(wl: ti.template(), w, x, r):
    kind = wl.kind[w]
    p = wl.p[w]
    delta = -1.0
    n = ti.Vector.zero(wl.dtype, wl.dim)
    vw = wl.vel[w]
    if kind == PLANE:
        # one-sided: the particle lives on the side the normal points to
        dist = (x - p).dot(wl.n[w])
        delta = r - dist
        n = -wl.n[w]
    elif kind == FACET:
        e1 = wl.e1[w]
        rel = x - p
        c = p + ti.min(1.0, ti.max(0.0, rel.dot(e1) / e1.dot(e1))) * e1
        if ti.static(wl.dim == 3):
            e2 = wl.e2[w]
            c += ti.min(1.0, ti.max(0.0, rel.dot(e2) / e2.dot(e2))) * e2
        dvec = c - x
        dist = dvec.norm()
        if dist > 0.0:
            n = dvec / dist
            delta = r - dist
    elif kind == CYLINDER:
        axis = wl.n[w]
        rel = x - p
        axial = rel.dot(axis)
        radial = rel - axial * axis
        rho = radial.norm()
        h = wl.half_height[w]
        if rho > 0.0 and (h <= 0.0 or ti.abs(axial) <= h):
            n = radial / rho
            delta = r + rho - wl.radius[w]
            vw += wl.radial_vel[w] * n
    return delta, n, vw


def wall_contact_np(spec: dict, x: np.ndarray, r: np.ndarray):
    """numpy twin of :func:`wall_contact` for one wall over many particles:
    overlap, unit normal from centre to wall, contact point (for analysis)."""
    p = np.asarray(spec["point"], float)
    rel = x - p
    if spec["kind"] == "plane":
        nw = np.asarray(spec["normal"], float)
        dist = rel @ nw
        n = np.broadcast_to(-nw, x.shape).copy()
        delta = r - dist
    elif spec["kind"] == "facet":
        c = np.broadcast_to(p, x.shape).copy()
        for key in ("e1", "e2"):
            if key in spec and np.any(spec[key]):
                e = np.asarray(spec[key], float)
                c += np.clip(rel @ e / (e @ e), 0.0, 1.0)[:, None] * e
        dvec = c - x
        dist = np.linalg.norm(dvec, axis=1)
        n = dvec / np.maximum(dist, 1e-300)[:, None]
        delta = np.where(dist > 0, r - dist, -1.0)
    else:   # cylinder
        axis = np.asarray(spec["normal"], float)
        axial = rel @ axis
        radial = rel - axial[:, None] * axis
        rho = np.linalg.norm(radial, axis=1)
        n = radial / np.maximum(rho, 1e-300)[:, None]
        h = spec.get("half_height", 0.0)
        ok = (rho > 0) & ((h <= 0) | (np.abs(axial) <= h))
        delta = np.where(ok, r + rho - spec["radius"], -1.0)
    point = x + (r - 0.5 * np.maximum(delta, 0.0))[:, None] * n
    return delta, n, point


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    nv = np.linalg.norm(v)
    if nv == 0.0:
        raise ValueError("a wall normal or axis must not be the zero vector")
    return v / nv


def box_planes(lo, hi, open_sides=("top",)) -> list[dict]:
    """The planes of an axis-aligned box with normals pointing inwards.

    ``open_sides`` names the faces left out: ``xmin``, ``xmax``, ``ymin``, ``ymax``,
    ``zmin``, ``zmax``, and ``top`` (the max face of the last axis).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim = lo.size
    axes = "xyz"[:dim]
    opened = set(open_sides)
    if "top" in opened:
        opened.discard("top")
        opened.add(f"{axes[-1]}max")
    planes = []
    for a, name in enumerate(axes):
        for side, point, sign in (("min", lo, 1.0), ("max", hi, -1.0)):
            if f"{name}{side}" in opened:
                continue
            normal = np.zeros(dim)
            normal[a] = sign
            planes.append({"kind": "plane", "point": point.copy(), "normal": normal,
                           "name": f"{name}{side}"})
    return planes
