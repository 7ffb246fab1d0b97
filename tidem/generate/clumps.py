"""Clump templates: rigid bodies made of overlapping pebbles (PFC's clumps).

A template holds its pebbles in the *body frame*: the origin at the centre of
mass, the axes along the principal axes of inertia (3D: ascending principal
moments, so an elongated clump has its long axis along body x; 2D: body x along
the direction of the largest second moment of area).  Mass properties count the
overlaps once (the volume of the union of the pebbles, as PFC's clump templates).

Mass properties of a union of balls: every pebble p owns the part of its ball
not inside an earlier pebble, B_p minus (B_1 u ... u B_{p-1}).  Its moments are
the exact moments of the full ball minus those of the covered part, and the
covered part is integrated along rays from the centre of p: along a ray the
covered set is a union of intervals known in closed form (ray-ball
intersections), so the radial integrals are exact and only the directions are
sampled: Gauss-Legendre panels cut where the integrand has kinks or square
roots.  Non-overlapping pebbles are exact.  2D is exact to round-off (the circle
of directions is cut at every critical angle).  3D: pairwise overlaps are exact
(each is integrated about its own axis, where it is axisymmetric); the regions
where three or more pebbles meet are integrated on a finer fixed set of
directions and converge (about 1e-5 of the volume and moments for a crowded
five-pebble clump at the default, tests/unit/test_generate_clumps.py).

Pure numpy: no Taichi here.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# Gauss nodes per panel of the polar angle (3D: up to 3 panels, times 2 n azimuths;
# 2D: panels between the critical angles of all overlapping pebbles)
DEFAULT_DIRECTIONS = {3: 64, 2: 128}
EXCESS_REFINEMENT = 3      # 3D: finer directions where three or more pebbles meet
# relative spread of principal moments below which they count as equal (axisymmetric or
# isotropic templates keep their input axes, not arbitrary eigenvectors of round-off)
DEGENERATE_TOL = 1e-6


@dataclass(frozen=True)
class ClumpTemplate:
    """A clump shape in its body frame, for unit density.

    centres: (P, dim) pebble centres, relative to the centre of mass, in principal axes.
    radii: (P,) pebble radii.
    volume: volume of the union (2D: area; a unit thickness, as PFC2D).
    inertia: principal moments per unit density (3D: 3 values, ascending; 2D: the
        polar moment about the centre of mass, one value).
    bounding_radius: largest distance from the centre of mass to a pebble surface.
    frame: (dim, dim) rotation from the body frame to the frame the pebbles were
        given in (columns: principal axes in input coordinates).
    origin: centre of mass in input coordinates.
    """

    centres: np.ndarray
    radii: np.ndarray
    volume: float
    inertia: np.ndarray
    bounding_radius: float
    frame: np.ndarray
    origin: np.ndarray
    name: str = "clump"

    @property
    def dim(self) -> int:
        return self.centres.shape[1]

    @property
    def n_pebbles(self) -> int:
        return len(self.radii)

    @classmethod
    def from_pebbles(cls, centres, radii, name: str = "clump",
                     directions: int | None = None) -> "ClumpTemplate":
        """Template from pebble centres (P, dim) and radii (P,) in any frame."""
        c = np.asarray(centres, float)
        if c.ndim != 2 or c.shape[1] not in (2, 3) or len(c) == 0:
            raise ValueError(f"clump {name!r}: centres must be shaped (P, 2) or (P, 3), "
                             f"got {c.shape}")
        r = np.broadcast_to(np.asarray(radii, float), (len(c),)).copy()
        if np.any(~(r > 0)) or not np.all(np.isfinite(c)):
            k = int(np.flatnonzero(~(r > 0) | ~np.isfinite(c).all(1))[0])
            raise ValueError(f"clump {name!r}: pebble {k} needs a finite centre and a radius > 0")
        dim = c.shape[1]
        volume, com, second = union_moments(c, r, directions)
        frame, inertia = principal_frame(second, dim)
        body = (c - com) @ frame
        bound = float(np.max(np.linalg.norm(body, axis=1) + r))
        return cls(centres=body, radii=r, volume=volume, inertia=inertia, bounding_radius=bound,
                   frame=frame, origin=com, name=name)

    def scaled(self, factor: float) -> "ClumpTemplate":
        """The same shape with every length multiplied by ``factor``."""
        s = float(factor)
        if not s > 0:
            raise ValueError(f"clump {self.name!r}: scale must be > 0, got {factor}")
        return ClumpTemplate(self.centres * s, self.radii * s, self.volume * s**self.dim,
                             self.inertia * s ** (self.dim + 2), self.bounding_radius * s,
                             self.frame, self.origin * s, self.name)

    def mass(self, density: float) -> float:
        return density * self.volume

    def equivalent_radius(self) -> float:
        """Radius of the sphere (disk) of the same volume (area)."""
        if self.dim == 3:
            return (3.0 * self.volume / (4.0 * math.pi)) ** (1.0 / 3.0)
        return math.sqrt(self.volume / math.pi)


# ------------------------------------------------------------------ mass properties
def union_moments(centres, radii, directions: int | None = None):
    """Volume (2D: area), centre of mass and second moment ``S = int x x^T dV`` about
    the centre of mass of the union of balls (disks); overlaps counted once."""
    c = np.asarray(centres, float)
    r = np.asarray(radii, float)
    dim = c.shape[1]
    n_dir = directions or DEFAULT_DIRECTIONS[dim]
    vol = 0.0
    first = np.zeros(dim)
    second = np.zeros((dim, dim))
    for p in range(len(r)):
        v, m1, m2 = _ball_moments(c[p], r[p], dim)
        # touching pebbles (distance = r_p + r_q to round-off) share no volume
        earlier = [q for q in range(p)
                   if np.linalg.norm(c[q] - c[p]) < (r[q] + r[p]) * (1.0 - 1e-12)]
        if earlier:
            cv, cm1, cm2 = _covered_moments(c[p], r[p], c[earlier], r[earlier], dim, n_dir)
            v, m1, m2 = v - cv, m1 - cm1, m2 - cm2
        vol += v
        first += m1
        second += m2
    com = first / vol
    second_c = second - vol * np.outer(com, com)
    return vol, com, 0.5 * (second_c + second_c.T)


def _ball_moments(c, r, dim):
    """Exact volume, first and second moments (about the origin) of a ball or disk."""
    if dim == 3:
        v = 4.0 / 3.0 * math.pi * r**3
        k = r**2 / 5.0          # int x_i x_j over the ball about its centre = k v delta_ij
    else:
        v = math.pi * r**2
        k = r**2 / 4.0
    return v, v * c, v * (k * np.eye(dim) + np.outer(c, c))


def _critical_cosines(cp, rp, cq, rq):
    """cos of the half-angles, seen from cp, of the cone tangent to ball q (where
    the covered length of a ray grows as a square root; None when cp is inside q)
    and of the circle where the two surfaces meet (a kink)."""
    dist = float(np.linalg.norm(cq - cp))
    mu_c = (rp * rp + dist * dist - rq * rq) / (2.0 * rp * dist)
    # (centre of p on the surface of q, to round-off: the cone opens to mu_t = 0)
    mu_t = (math.sqrt(max(dist * dist - rq * rq, 0.0)) / dist
            if dist >= rq * (1.0 - 1e-9) else None)
    return mu_t, mu_c


def _directions(dim, n, cp, rp, cq, rq):
    """Quadrature directions ``u`` and weights (sum 4 pi / 2 pi) around pebble p,
    for the balls ``cq, rq`` (K, dim), (K,) that overlap it.

    3D: the polar axis points to the first ball q, so that its share of the
    covered set is axisymmetric (the azimuth sum is then exact), and the polar
    angle is cut into panels at q's critical angles (:func:`_critical_cosines`);
    the square-root onset at the tangent cone is removed by the substitution
    angle = edge + h s^2.  2D: the circle is cut at the critical angles of every
    ball.  Gauss-Legendre on each panel."""
    if dim == 2:
        edges, roots = {-math.pi, math.pi}, set()
        for c, r in zip(cq, rq):
            beta = math.atan2(c[1] - cp[1], c[0] - cp[0])
            mu_t, mu_c = _critical_cosines(cp, rp, c, r)
            for m, root in ((mu_t, True), (mu_c, False)):
                if m is not None and -1.0 < m < 1.0:
                    for side in (-1.0, 1.0):
                        ang = (beta + side * math.acos(m) + math.pi) % (2.0 * math.pi) - math.pi
                        edges.add(ang)
                        if root:
                            roots.add(ang)
        # rays through a point where two boundaries cross inside p: the union kinks
        for a in range(len(rq)):
            for b in range(a):
                for pt in _circle_crossings(cq[a], rq[a], cq[b], rq[b]):
                    if np.linalg.norm(pt - cp) < rp:
                        edges.add(math.atan2(pt[1] - cp[1], pt[0] - cp[0]))
        th, w = _panel_nodes(sorted(edges), roots, n)
        return np.stack([np.cos(th), np.sin(th)], 1), w
    mu_t, mu_c = _critical_cosines(cp, rp, cq[0], rq[0])
    edges = sorted({-1.0, 1.0, *(m for m in (mu_c, mu_t) if m is not None and -1.0 < m < 1.0)})
    mu, wmu = _panel_nodes(edges, set() if mu_t is None else {mu_t}, n)
    nphi = 2 * n
    phi = (np.arange(nphi) + 0.5) * (2.0 * math.pi / nphi)
    s = np.sqrt(np.clip(1.0 - mu**2, 0.0, None))
    local = np.stack([np.outer(s, np.cos(phi)), np.outer(s, np.sin(phi)),
                      np.outer(mu, np.ones(nphi))], -1).reshape(-1, 3)
    w = np.outer(wmu, np.full(nphi, 2.0 * math.pi / nphi)).ravel()
    return np.einsum("ni,ji->nj", local, _frame_with_z(cq[0] - cp)), w


@functools.lru_cache(maxsize=8)
def _gauss01(n):
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, wx = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * wx


def _circle_crossings(c1, r1, c2, r2):
    """The points where two circles cross (none, or two)."""
    d = float(np.linalg.norm(c2 - c1))
    if d >= r1 + r2 or d <= abs(r1 - r2) or d == 0.0:
        return []
    a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    e = (c2 - c1) / d
    mid = c1 + a * e
    perp = np.array([-e[1], e[0]])
    return [mid + h * perp, mid - h * perp]


def _panel_nodes(edges, roots, n):
    """Gauss-Legendre nodes and weights on the panels between ``edges``; a panel
    ending at a point of ``roots`` (square-root behaviour there) is mapped by
    x = root +- h s^2, which makes the integrand smooth in s."""
    s, ws = _gauss01(n)
    nodes, weights = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        h = b - a
        if a in roots:
            nodes.append(a + h * s * s)
            weights.append(2.0 * h * s * ws)
        elif b in roots:
            nodes.append(b - h * s * s)
            weights.append(2.0 * h * s * ws)
        else:
            nodes.append(a + h * s)
            weights.append(h * ws)
    return np.concatenate(nodes), np.concatenate(weights)


def _frame_with_z(axis):
    """Rotation whose third column is the unit vector ``axis``."""
    e3 = axis / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(e3)))]
    e1 = np.cross(helper, e3)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(e3, e1), e3], 1)


def _covered_moments(cp, rp, cq, rq, dim, n_dir):
    """Moments of the part of ball p inside the balls q, integrated along rays from cp.

    3D: the sum of the pairwise intersections B_p n B_q, each integrated about its
    own q (exact to round-off), minus the excess of that sum over the union,
    non-zero only where three or more balls meet, integrated about the nearest q
    with ``EXCESS_REFINEMENT`` times the directions.  2D: the union directly, on
    panels cut at every critical angle (exact to round-off)."""
    if dim == 2:
        u, w = _directions(2, n_dir, cp, rp, cq, rq)
        return _ray_moments(u, w, cp, rp, cq, rq, excess=False)
    total = [0.0, np.zeros(dim), np.zeros((dim, dim))]
    for k in range(len(rq)):
        u, w = _directions(dim, n_dir, cp, rp, cq[k:k + 1], rq[k:k + 1])
        for i, part in enumerate(_ray_moments(u, w, cp, rp, cq[k:k + 1], rq[k:k + 1], False)):
            total[i] = total[i] + part
    if len(rq) > 1:
        k = int(np.argmin(np.linalg.norm(cq - cp, axis=1)))
        near = np.r_[k, np.delete(np.arange(len(rq)), k)]
        u, w = _directions(dim, EXCESS_REFINEMENT * n_dir, cp, rp, cq[near], rq[near])
        for i, part in enumerate(_ray_moments(u, w, cp, rp, cq, rq, True)):
            total[i] = total[i] - part
    return tuple(total)


def _ray_moments(u, w, cp, rp, cq, rq, excess):
    """Moments over the points cp + t u, 0 <= t <= rp, inside the balls q, summed
    over the quadrature directions ``u`` (weights ``w``); with ``excess`` the sum
    over the balls of their own moments minus those of their union (the parts
    where they overlap, counted once less than they are covered).

    A ray lies in ball q for t in (-b - s, -b + s), b = u.(cp - cq),
    s^2 = b^2 - |cp - cq|^2 + rq^2, clipped to [0, rp]; the union of the
    intervals is swept in order of their starts.  The volume element is
    t^(dim-1) dt dOmega, so the moments need int t^k dt for k = dim-1 .. dim+1, in
    closed form.  Rays through too few balls to matter are dropped first."""
    dim = len(cp)
    d = cp - cq                                       # (K, dim)
    b = np.einsum("ni,ki->nk", u, d)                  # (N, K); einsum: no BLAS threads
    disc = b**2 - (d**2).sum(1)[None, :] + rq[None, :] ** 2
    hit = disc > 0.0
    keep = hit.sum(1) >= (2 if excess else 1)
    u, w, b, disc, hit = u[keep], w[keep], b[keep], disc[keep], hit[keep]
    s = np.sqrt(np.where(hit, disc, 0.0))
    lo = np.where(hit, np.clip(-b - s, 0.0, rp), rp)
    hi = np.where(hit, np.clip(-b + s, 0.0, rp), rp)
    order = np.argsort(lo, axis=1)
    lo = np.take_along_axis(lo, order, 1)
    hi = np.take_along_axis(hi, order, 1)
    j = dim - 1
    mom = np.zeros((3, len(u)))                       # int t^(j+a) dt over the set
    reach = np.zeros(len(u))
    for k in range(lo.shape[1]):
        a = np.maximum(lo[:, k], reach)
        e = np.maximum(hi[:, k], a)
        for m in range(3):
            p = j + m + 1
            if excess:     # each interval in full, less its part in the union
                mom[m] += (np.maximum(hi[:, k], lo[:, k]) ** p - lo[:, k] ** p - e**p + a**p) / p
            else:
                mom[m] += (e**p - a**p) / p
        reach = np.maximum(reach, e)
    vol = float(w @ mom[0])
    mu = np.einsum("n,ni->i", w * mom[1], u)          # int (x - cp) dV
    uu = np.einsum("n,ni,nj->ij", w * mom[2], u, u, optimize=False)   # int (x-cp)(x-cp)^T dV
    first = vol * cp + mu
    second = vol * np.outer(cp, cp) + np.outer(cp, mu) + np.outer(mu, cp) + uu
    return vol, first, second


def principal_frame(second, dim):
    """Body frame (columns: principal axes) and principal moments per unit density.

    3D: the inertia tensor ``tr(S) I - S`` with ascending moments; 2D: the axes of
    the second moment of area (largest first) and the polar moment ``tr(S)``.
    Moments equal to ``DEGENERATE_TOL`` are made exactly equal and their axes taken
    from the input frame, so a symmetric template keeps its symmetry exactly."""
    if dim == 2:
        vals, vecs = np.linalg.eigh(second)
        vals, vecs = vals[::-1], vecs[:, ::-1]
        if vals[0] - vals[1] <= DEGENERATE_TOL * vals[0]:
            vecs = np.eye(2)
        if np.linalg.det(vecs) < 0:
            vecs[:, 1] *= -1.0
        return vecs, np.array([np.trace(second)])
    tensor = np.trace(second) * np.eye(3) - second
    vals, vecs = np.linalg.eigh(tensor)
    scale = vals[-1]
    same01 = vals[1] - vals[0] <= DEGENERATE_TOL * scale
    same12 = vals[2] - vals[1] <= DEGENERATE_TOL * scale
    if same01 and same12:
        vals, vecs = np.full(3, vals.mean()), np.eye(3)
    elif same01 or same12:
        odd = 2 if same01 else 0                       # the distinct axis
        pair = [0, 1] if same01 else [1, 2]
        vals[pair] = vals[pair].mean()
        axis = vecs[:, odd]
        # the pair: the input axes least aligned with the distinct axis, made orthogonal
        ref = np.eye(3)[int(np.argmin(np.abs(axis)))]
        e = ref - axis * (ref @ axis)
        e /= np.linalg.norm(e)
        others = [e, np.cross(axis, e)]
        vecs = np.empty((3, 3))
        vecs[:, odd] = axis
        vecs[:, pair[0]], vecs[:, pair[1]] = others
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] *= -1.0
    return vecs, vals


# ------------------------------------------------------------------ generated shapes
def elongated(aspect_ratio: float, n_pebbles: int, dim: int = 3,
              directions: int | None = None) -> ClumpTemplate:
    """Equal pebbles on a line, length / width = ``aspect_ratio``, bounding radius 1.

    The pebbles (radius 1 / aspect_ratio) span the length exactly; they must at
    least touch, so ``n_pebbles >= aspect_ratio`` (more pebbles: a smoother rod)."""
    ar = float(aspect_ratio)
    if ar < 1.0:
        raise ValueError(f"elongated clump: aspect ratio must be >= 1, got {aspect_ratio}")
    n = int(n_pebbles)
    if n < 1 or (n == 1 and ar != 1.0):
        raise ValueError(f"elongated clump: {n_pebbles} pebbles cannot make aspect ratio {ar}")
    r = 1.0 / ar
    half = 1.0 - r                                     # centre of the end pebbles
    if n > 1 and 2.0 * half / (n - 1) > 2.0 * r * (1.0 + 1e-12):
        raise ValueError(f"elongated clump: {n} pebbles do not touch at aspect ratio {ar}; "
                         f"use at least {math.ceil(ar)}")
    c = np.zeros((n, dim))
    c[:, 0] = np.linspace(-half, half, n) if n > 1 else 0.0
    return ClumpTemplate.from_pebbles(c, np.full(n, r), name=f"elongated{ar:g}x{n}",
                                      directions=directions)


POLYHEDRA = {
    "tetrahedron": np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float),
    "octahedron": np.vstack([np.eye(3), -np.eye(3)]),
    "cube": np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float),
}


def angular(shape: str | int = "tetrahedron", dim: int = 3, core_radius: float = 0.55,
            vertex_radius: float = 0.35, irregularity: float = 0.0, seed: int | None = None,
            directions: int | None = None) -> ClumpTemplate:
    """A core pebble with smaller pebbles at the vertices of a polyhedron (3D) or
    polygon (2D), bounding radius 1: an angular grain.

    shape: 3D ``tetrahedron``, ``octahedron``, ``cube`` or a vertex count (random
    directions); 2D a vertex count (regular polygon).  ``irregularity`` in [0, 1)
    jitters the vertex directions (fraction of the vertex spacing) and shrinks the
    vertex distances by up to that fraction, with ``seed``."""
    if not 0.0 < vertex_radius < 1.0 or not 0.0 < core_radius <= 1.0:
        raise ValueError("angular clump: radii must be in (0, 1] (the bounding radius is 1)")
    if not 0.0 <= irregularity < 1.0:
        raise ValueError(f"angular clump: irregularity must be in [0, 1), got {irregularity}")
    rng = np.random.default_rng(seed)
    dirs = _vertex_directions(shape, dim, rng)
    nv = len(dirs)
    spacing = 2.0 * math.pi / nv if dim == 2 else math.sqrt(4.0 * math.pi / nv)
    if irregularity > 0.0:
        dirs = dirs + irregularity * spacing * rng.uniform(-0.5, 0.5, dirs.shape)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    reach = (1.0 - vertex_radius) * (1.0 - irregularity * rng.uniform(0.0, 1.0, nv))
    if np.any(reach > core_radius + vertex_radius):
        raise ValueError("angular clump: vertex pebbles do not overlap the core; raise "
                         "core_radius or vertex_radius")
    centres = np.vstack([np.zeros((1, dim)), dirs * reach[:, None]])
    radii = np.concatenate([[core_radius], np.full(nv, vertex_radius)])
    t = ClumpTemplate.from_pebbles(centres, radii, name=f"angular-{shape}", directions=directions)
    return t.scaled(1.0 / t.bounding_radius)


def _vertex_directions(shape, dim, rng):
    if dim == 2:
        if isinstance(shape, str):
            shape = {"triangle": 3, "square": 4, "pentagon": 5, "hexagon": 6}.get(shape)
            if shape is None:
                raise ValueError("angular clump (2D): shape must be a vertex count or one of "
                                 "triangle, square, pentagon, hexagon")
        if int(shape) < 2:
            raise ValueError("angular clump (2D): at least 2 vertices")
        th = 2.0 * math.pi * np.arange(int(shape)) / int(shape) + 0.5 * math.pi
        return np.stack([np.cos(th), np.sin(th)], 1)
    if isinstance(shape, str):
        if shape not in POLYHEDRA:
            raise ValueError(f"angular clump: shape {shape!r} is not one of "
                             f"{', '.join(POLYHEDRA)} or a vertex count")
        v = POLYHEDRA[shape]
        return v / np.linalg.norm(v, axis=1, keepdims=True)
    if int(shape) < 2:
        raise ValueError("angular clump: at least 2 vertices")
    v = rng.normal(size=(int(shape), 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# ------------------------------------------------------------------ closed forms
def lens_volume(r1: float, r2: float, d: float) -> float:
    """Volume of the intersection of two balls (radii r1, r2, centres d apart)."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return 4.0 / 3.0 * math.pi * min(r1, r2) ** 3
    poly = d * d + 2 * d * r2 - 3 * r2 * r2 + 2 * d * r1 + 6 * r1 * r2 - 3 * r1 * r1
    return math.pi * (r1 + r2 - d) ** 2 * poly / (12 * d)


# ------------------------------------------------------------------ from a case file
def template_from_spec(spec: dict, dim: int) -> ClumpTemplate:
    """A template from a case's ``grains`` mapping: ``{type: elongated, aspect_ratio,
    pebbles}`` or ``{type: angular, shape, core_radius, vertex_radius, irregularity,
    seed}`` (keys left out or None take the functions' defaults; an angular shape's
    is a triangle in 2D, a tetrahedron in 3D)."""
    kind = spec.get("type")
    args = {k: v for k, v in spec.items() if k != "type" and v is not None}
    if kind == "elongated":
        return elongated(args.pop("aspect_ratio", 2.0), args.pop("pebbles", 2), dim=dim, **args)
    if kind == "angular":
        args.setdefault("shape", "triangle" if dim == 2 else "tetrahedron")
        return angular(dim=dim, **args)
    raise ValueError(f"clump template {kind!r} is not one of elongated, angular")
