"""Crushable clusters: aggregates of disks (2D) / spheres (3D) held by parallel bonds
(seed 004 §2.2: "an aggregate of several disks bound by breakable parallel bonds";
Potyondy & Cundall 2004 for the bond, :mod:`tidem.core.bonds`).

Templates (unit size, centroid at the origin, :class:`ClusterTemplate`):

* :func:`compact` -- the small shapes of seed 004 Fig. 3 in spirit: 4 disks as a
  rhombus of two equilateral triangles and 5 disks as a row of three under a row of
  two (2D); a tetrahedron of 4 and a triangular bipyramid of 5 spheres (3D);
* :func:`aggregate` -- a dense packing (a hexagonal / FCC lattice, randomly shifted
  and turned, radii optionally jittered) clipped to an ellipse / ellipsoid or a
  random convex polygon / polyhedron, keeping the ``n`` elements deepest inside.

The size ``d`` of a cluster is its circumscribed diameter about its centroid
(:func:`tidem.lab.crushing.specimen_size`), the stone size of Marsal's law.

:class:`BondLaw` gives the bond of a cluster of size d: modulus ``E_b`` (PFC's
``kn = E_b / (R1 + R2)`` per unit area, so geometrically similar clusters are
equally stiff in strain), and strengths that scale with size,
``sigma_c(d) = sigma_ref (d / d_ref)^beta`` (:mod:`tidem.breakage.marsal` finds
beta and sigma_ref).  :func:`add_clusters` adds clusters to a World and bonds every
touching pair *within* a cluster (never across), returning a :class:`ClusterSet`
for the bookkeeping:

* :func:`fragments` -- connected components of the intact bonds
  (scipy.sparse.csgraph): which fragment each element is in;
* :func:`breakage` -- per cluster broken bonds and fragments, and B_g, the fraction
  by mass of the clusters that have broken (seed 004 Fig. 2, Marsal's B_g);
* :func:`fragment_sizes` -- the fragments' sizes and masses, and their grading.

:func:`cluster_packing` places clusters of a size distribution in a box (random
sequential insertion of their circumscribed circles / spheres), and
:func:`contract_clusters` densifies such a sample by moving whole clusters, not
their elements, towards the centre (seed 003 §2.3's contraction, cluster-rigid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..core import bonds as bondlib
from ..lab.crushing import specimen_size

__all__ = ["ClusterTemplate", "compact", "aggregate", "template", "BondLaw", "ClusterSet",
           "add_clusters", "fragments", "breakage", "fragment_sizes", "cluster_packing",
           "contract_clusters", "rotation", "set_strength", "TEMPLATE_KINDS", "templates_from_spec",
           "bond_law_from_spec", "broken_state", "ClusterWatch", "random_box_cluster_sample"]

TEMPLATE_KINDS = ("compact4", "compact5", "ellipse", "polygon")


# ---------------------------------------------------------------------- templates
@dataclass
class ClusterTemplate:
    """Element centres and radii of a cluster of size 1 (circumscribed diameter),
    centroid (area / volume weighted) at the origin."""

    positions: np.ndarray
    radii: np.ndarray
    name: str = "cluster"

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def n(self) -> int:
        return len(self.radii)

    def scaled(self, d: float, rot: np.ndarray | None = None, centre=None) -> tuple:
        """Centres and radii at size ``d``, turned by ``rot`` and moved to ``centre``."""
        x = self.positions * d
        if rot is not None:
            x = x @ np.asarray(rot).T
        if centre is not None:
            x = x + np.asarray(centre, float)
        return x, self.radii * d


def _normalised(x: np.ndarray, r: np.ndarray, name: str) -> ClusterTemplate:
    w = r ** x.shape[1]
    x = x - (x * w[:, None]).sum(0) / w.sum()
    s = specimen_size(x, r)
    return ClusterTemplate(x / s, r / s, name)


def compact(n: int, dim: int = 2) -> ClusterTemplate:
    """Seed 004 Fig. 3 in spirit: equal touching elements, 4 or 5 of them."""
    s3 = math.sqrt(3.0)
    if dim == 2:
        shapes = {4: [(0, 0), (2, 0), (1, s3), (3, s3)],                  # rhombus
                  5: [(0, 0), (2, 0), (4, 0), (1, s3), (3, s3)]}          # 3 + 2 rows
    elif dim == 3:
        h = 2.0 * math.sqrt(2.0 / 3.0)
        base = [(0, 0, 0), (2, 0, 0), (1, s3, 0)]
        c = (1.0, s3 / 3.0)
        shapes = {4: base + [(c[0], c[1], h)],                               # tetrahedron
                  5: base + [(c[0], c[1], h), (c[0], c[1], -h)]}             # bipyramid
    else:
        raise ValueError(f"compact cluster: dim must be 2 or 3, got {dim}")
    if n not in shapes:
        raise ValueError(f"compact cluster: n must be 4 or 5, got {n}")
    return _normalised(np.array(shapes[n], float), np.ones(n), f"compact{n}")


def rotation(dim: int, rng) -> np.ndarray:
    """A uniformly random rotation matrix."""
    if dim == 2:
        a = rng.uniform(0.0, 2.0 * math.pi)
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    q, rr = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(rr))
    return q if np.linalg.det(q) > 0 else -q


def _lattice(dim: int, spacing: float, extent: float, rng) -> np.ndarray:
    """Hexagonal (2D) / FCC (3D) points of nearest distance ``spacing`` covering a
    ball of radius ``extent``, randomly shifted and turned."""
    if dim == 2:
        basis = spacing * np.array([[1.0, 0.0], [0.5, math.sqrt(3.0) / 2.0]])
    else:
        basis = spacing / math.sqrt(2.0) * np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0],
                                                     [0.0, 1.0, 1.0]])
    m = int(math.ceil(2.0 * extent / spacing)) + 2
    grid = np.stack(np.meshgrid(*[np.arange(-m, m + 1)] * dim, indexing="ij"), -1).reshape(-1, dim)
    pts = (grid + rng.uniform(size=dim)) @ basis
    pts = pts @ rotation(dim, rng).T
    return pts[np.linalg.norm(pts, axis=1) <= extent + spacing]


def _gauge(points: np.ndarray, shape: str, semi_axes: np.ndarray, rng, vertices: int):
    """Gauge of the shape at the points (< 1 inside) and the shape's measure."""
    dim = points.shape[1]
    if shape == "ellipse":
        g = np.sqrt(((points / semi_axes) ** 2).sum(1))
        measure = (math.pi if dim == 2 else 4.0 / 3.0 * math.pi) * float(np.prod(semi_axes))
        return g, measure
    from scipy.spatial import ConvexHull

    # random convex polygon / polyhedron: the hull of points on the ellipse / ellipsoid
    for _ in range(100):
        v = rng.normal(size=(vertices, dim))
        v = v / np.linalg.norm(v, axis=1, keepdims=True) * semi_axes
        try:
            hull = ConvexHull(v)
        except Exception:       # degenerate draw: try again
            continue
        if hull.volume > 0.3 * (math.pi if dim == 2 else 4.19) * float(np.prod(semi_axes)):
            break
    a, b = hull.equations[:, :-1], hull.equations[:, -1]
    g = (points @ a.T / -b).max(1)
    return g, float(hull.volume)


def aggregate(n: int, dim: int = 2, shape: str = "ellipse", aspect=1.0, vertices: int = 7,
              jitter: float = 0.0, rng=None) -> ClusterTemplate:
    """A generated cluster of ``n`` elements: a dense lattice packing clipped to
    ``shape`` ("ellipse": ellipse / ellipsoid with semi-axes ``1, 1/aspect`` (3D:
    ``aspect`` may be two ratios), "polygon": a random convex polygon / polyhedron
    of ``vertices`` corners on that ellipse), keeping the ``n`` elements deepest
    inside.  ``jitter``: radii shrunk by up to this fraction at random (polydisperse
    elements): neighbours are then up to ``2 jitter / (1 - jitter)`` of the smaller
    radius apart, so their bonds need a :class:`BondLaw` ``gap`` of at least that."""
    from ..generate.psd import as_rng

    rng = as_rng(rng)
    if dim not in (2, 3):
        raise ValueError(f"aggregate cluster: dim must be 2 or 3, got {dim}")
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"aggregate cluster: n must be a whole number >= 2, got {n}")
    if shape not in ("ellipse", "polygon"):
        raise ValueError(f"aggregate cluster: shape {shape!r} is not one of ellipse, polygon")
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"aggregate cluster: jitter must be in [0, 0.5), got {jitter}")
    ratios = np.broadcast_to(np.asarray(aspect, float), (dim - 1,))
    if np.any(ratios < 1.0):
        raise ValueError(f"aggregate cluster: aspect must be >= 1, got {aspect}")
    semi = np.concatenate([[1.0], 1.0 / ratios])
    probe = _lattice(dim, 1.0, 1.0, rng)      # the shape is drawn once, on the unit lattice
    _, measure = _gauge(probe, shape, semi, np.random.default_rng(rng.integers(2**32)), vertices)
    # spacing s: n cells of the lattice (2D: s^2 sqrt3/2; 3D: s^3 / sqrt2) fill the shape
    cell = math.sqrt(3.0) / 2.0 if dim == 2 else 1.0 / math.sqrt(2.0)
    spacing = (measure / (n * cell)) ** (1.0 / dim)
    shape_rng = np.random.default_rng(rng.integers(2**32))
    pts = _lattice(dim, spacing, 1.0, rng)
    g, _ = _gauge(pts, shape, semi, shape_rng, vertices)
    if len(pts) < n:
        raise ValueError(f"aggregate cluster: the lattice holds fewer than {n} elements")
    keep = np.argsort(g, kind="stable")[:n]
    r = 0.5 * spacing * (1.0 - jitter * rng.uniform(size=n))
    return _normalised(pts[keep], r, f"{shape}{n}")


def template(kind: str, dim: int = 2, n: int = 12, rng=None, **options) -> ClusterTemplate:
    """A template by name: compact4, compact5, ellipse or polygon (``aggregate``)."""
    if kind == "compact4":
        return compact(4, dim)
    if kind == "compact5":
        return compact(5, dim)
    if kind in ("ellipse", "polygon"):
        return aggregate(n, dim, shape=kind, rng=rng, **options)
    raise ValueError(f"cluster template {kind!r} is not one of {', '.join(TEMPLATE_KINDS)}")


# ---------------------------------------------------------------------- bonds
@dataclass
class BondLaw:
    """Parallel bonds of a cluster of size d (Potyondy & Cundall 2004):
    ``kn = modulus / (R1 + R2)`` (Pa/m), ``ks = kn / stiffness_ratio``, radius
    ``radius_multiplier x min(R1, R2)``, tensile strength
    ``sigma_c(d) = tensile_strength (d / d_ref)^size_exponent``, cohesion
    ``cohesion_ratio x sigma_c(d)``, friction angle ``friction_angle`` (degrees).
    ``gap``: pairs within this fraction of the smaller radius are bonded."""

    modulus: float
    tensile_strength: float
    d_ref: float = 0.05
    size_exponent: float = 0.0
    cohesion_ratio: float = 1.0
    friction_angle: float = 0.0
    stiffness_ratio: float = 1.0
    radius_multiplier: float = 1.0
    gap: float = 1e-6

    def __post_init__(self):
        for name in ("modulus", "tensile_strength", "d_ref", "cohesion_ratio", "stiffness_ratio",
                     "radius_multiplier"):
            if not getattr(self, name) > 0:
                raise ValueError(f"BondLaw: {name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.friction_angle < 90.0:
            raise ValueError(f"BondLaw: friction_angle must be in [0, 90), got {self.friction_angle}")
        if not self.gap >= 0.0:
            raise ValueError(f"BondLaw: gap must be >= 0, got {self.gap}")

    def strength(self, d) -> np.ndarray:
        """Tensile strength of the bonds of a cluster of size ``d``."""
        return self.tensile_strength * (np.asarray(d, float) / self.d_ref) ** self.size_exponent

    def with_(self, **changes) -> "BondLaw":
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


@dataclass
class ClusterSet:
    """Clusters in a World: ``members`` (particle ids of each cluster), ``sizes``,
    ``cluster_of`` (cluster of each particle id, -1 for others), ``bond_cluster``
    (cluster of each bond index of the World, -1 for bonds of others), ``law``."""

    members: list
    sizes: np.ndarray
    cluster_of: np.ndarray
    bond_cluster: np.ndarray
    law: BondLaw | None

    @property
    def n(self) -> int:
        return len(self.members)


def _intra_pairs(x: np.ndarray, r: np.ndarray, owner: np.ndarray, gap: float) -> tuple:
    """Pairs (rows) of one cluster whose surface gap is at most ``gap`` x min radius."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()) * (1.0 + gap), output_type="ndarray")
    if not len(pairs):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(x[b] - x[a], axis=1)
    keep = (owner[a] == owner[b]) & (d - r[a] - r[b] <= gap * np.minimum(r[a], r[b]))
    return a[keep].astype(np.int64), b[keep].astype(np.int64)


def add_clusters(world, clusters: list, material=0, law: BondLaw | None = None,
                 group: int = 0) -> ClusterSet:
    """Add clusters (``(x, r)`` per cluster, world coordinates) to ``world`` as
    particles of ``material`` and bond each cluster's touching pairs with ``law``
    (None: unbonded, e.g. a rigid-clump comparison)."""
    if not clusters:
        raise ValueError("add_clusters: no clusters")
    xs = [np.asarray(c[0], float) for c in clusters]
    rs = [np.asarray(c[1], float) for c in clusters]
    sizes = np.array([specimen_size(x, r) for x, r in zip(xs, rs)])
    owner = np.concatenate([np.full(len(r), k) for k, r in enumerate(rs)])
    x, r = np.concatenate(xs), np.concatenate(rs)
    ids = np.asarray(world.add_particles(x, r, material=material, group=group), np.int64)
    members = np.split(ids, np.cumsum([len(q) for q in rs])[:-1])
    cluster_of = np.full(world.n, -1, np.int64)
    cluster_of[ids] = owner
    n_old = world.n_bonds
    bond_cluster = np.full(n_old, -1, np.int64)
    if law is not None:
        a, b = _intra_pairs(x, r, owner, law.gap)
        _install(world, ids[a], ids[b], r[a], r[b], law, law.strength(sizes[owner[a]]))
        bond_cluster = np.concatenate([bond_cluster, owner[a]])
    return ClusterSet(members, sizes, cluster_of, bond_cluster, law)


def _install(world, i, j, ri, rj, law: BondLaw, sigma_c):
    """Parallel bonds with per-bond stiffness and strength, appended to the World's
    (the bond model and its parameter layout are :mod:`tidem.core.bonds`')."""
    prm = bondlib.bond_parameters(world.dim, "parallel", ri, rj,
                                  radius_multiplier=law.radius_multiplier, kn=1.0, ks=1.0,
                                  tensile_strength=1.0, cohesion=1.0,
                                  friction_angle=law.friction_angle)
    prm[:, bondlib.K_N] = law.modulus / (ri + rj)
    prm[:, bondlib.K_S] = prm[:, bondlib.K_N] / law.stiffness_ratio
    prm[:, bondlib.S_1] = sigma_c
    prm[:, bondlib.S_2] = law.cohesion_ratio * sigma_c
    k = len(i)
    old = world.B.to_numpy() if world.B is not None else bondlib.Bonds.empty(world.dim)
    new = {"ij": np.stack([i, j], 1).astype(np.int32),
           "model": np.full(k, bondlib.PARALLEL, np.int32), "state": np.zeros(k, np.int32),
           "prm": prm, "st": np.zeros((k, bondlib.state_size(world.dim))),
           "t_break": np.zeros(k), "x_break": np.zeros((k, world.dim))}
    world._install_bonds({key: np.concatenate([old[key], new[key]]) for key in new})


def set_strength(world, cs: ClusterSet, law: BondLaw):
    """Give the clusters' bonds the strengths of ``law`` at their cluster's size
    (tensile ``sigma_c(d)``, cohesion ``cohesion_ratio x sigma_c(d)``) and make
    ``law`` the set's; stiffness, radius and state stay.  For calibration loops that
    restore one World (``load_state``) instead of building a new one."""
    if world.B is None or not len(cs.bond_cluster):
        raise ValueError("set_strength: the clusters have no bonds")
    d = world.B.to_numpy()
    own = np.flatnonzero(cs.bond_cluster >= 0)
    sigma = law.strength(cs.sizes[cs.bond_cluster[own]])
    d["prm"][own, bondlib.S_1] = sigma
    d["prm"][own, bondlib.S_2] = law.cohesion_ratio * sigma
    world._install_bonds(d)
    cs.law = law


# ---------------------------------------------------------------------- bookkeeping
def fragments(world, cs: ClusterSet) -> np.ndarray:
    """Fragment label of each particle id: connected components of the intact bonds
    among the clusters' elements (scipy.sparse.csgraph); -1 outside clusters."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = world.n
    b = world.bonds()
    own = np.zeros(len(b["i"]), bool)
    own[: len(cs.bond_cluster)] = cs.bond_cluster >= 0
    keep = b["intact"] & own
    g = coo_matrix((np.ones(int(keep.sum())), (b["i"][keep], b["j"][keep])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    labels = labels.astype(np.int64)
    labels[_cluster_of(cs, n) < 0] = -1
    return labels


def _cluster_of(cs: ClusterSet, n: int) -> np.ndarray:
    """Cluster of each of the first ``n`` particle ids (-1: added after the clusters)."""
    out = np.full(n, -1, np.int64)
    k = min(n, len(cs.cluster_of))
    out[:k] = cs.cluster_of[:k]
    return out


def breakage(world, cs: ClusterSet, broken_by: str = "split") -> dict:
    """Per cluster: ``broken_bonds``, ``bonds``, ``fragments``, ``broken`` (split into
    two or more fragments, or with ``broken_by="bond"`` any broken bond), and
    ``B_g``: the mass fraction of the clusters that broke (Marsal's B_g, seed 004
    Fig. 2); ``fraction_broken_bonds`` of all cluster bonds."""
    if broken_by not in ("split", "bond"):
        raise ValueError(f"breakage: broken_by {broken_by!r} is not one of split, bond")
    b = world.bonds()
    bc = np.full(len(b["i"]), -1, np.int64)
    bc[: len(cs.bond_cluster)] = cs.bond_cluster
    ok = bc >= 0
    total = np.bincount(bc[ok], minlength=cs.n)
    broken = np.bincount(bc[ok], weights=~b["intact"][ok], minlength=cs.n).astype(int)
    labels = fragments(world, cs)
    nfrag = np.array([len(np.unique(labels[m])) for m in cs.members])
    is_broken = nfrag > 1 if broken_by == "split" else broken > 0
    mass = world.masses
    cmass = np.array([mass[m].sum() for m in cs.members])
    return {"bonds": total, "broken_bonds": broken, "fragments": nfrag, "broken": is_broken,
            "B_g": float(cmass[is_broken].sum() / cmass.sum()),
            "fraction_broken_bonds": float(broken.sum() / max(1, total.sum()))}


def fragment_sizes(world, cs: ClusterSet, sieves=None) -> dict:
    """Every fragment: ``cluster``, ``mass``, ``size`` (circumscribed diameter),
    ``elements``; with ``sieves`` (sizes, m) the mass fraction finer than each
    (the fragments' grading curve)."""
    labels = fragments(world, cs)
    x, r, m = world.positions, world.radii, world.masses
    ids = np.flatnonzero(labels >= 0)
    order = ids[np.argsort(labels[ids], kind="stable")]
    cuts = np.flatnonzero(np.diff(labels[order])) + 1
    groups = np.split(order, cuts)
    out = {"cluster": np.array([cs.cluster_of[g[0]] for g in groups]),
           "mass": np.array([m[g].sum() for g in groups]),
           "size": np.array([specimen_size(x[g], r[g]) for g in groups]),
           "elements": np.array([len(g) for g in groups])}
    if sieves is not None:
        s = np.asarray(sieves, float)
        out["sieves"] = s
        out["passing"] = np.array([out["mass"][out["size"] <= d].sum() for d in s]) / out["mass"].sum()
    return out


# ---------------------------------------------------------------------- samples
def cluster_packing(templates: list, psd, lo, hi, rng, count=None, porosity=None,
                    weights=None) -> list:
    """Clusters in a box: circumscribed circles (spheres) of diameters drawn from
    ``psd`` placed by random sequential insertion (tidem.generate.packing), each
    filled with a template (chosen with ``weights``), turned at random.  Returns
    ``(x, r)`` per cluster."""
    from ..generate.packing import random_box
    from ..generate.psd import as_rng

    rng = as_rng(rng)
    pk = random_box(lo, hi, psd, rng, count=count, porosity=porosity)
    dim = pk.positions.shape[1]
    d = 2.0 * pk.radii * pk.radius_expansion if pk.radius_expansion < 1.0 else 2.0 * pk.radii
    d = np.minimum(d, 2.0 * pk.radii)      # never beyond the placed circle
    p = None if weights is None else np.asarray(weights, float) / np.sum(weights)
    pick = rng.choice(len(templates), size=len(d), p=p)
    return [templates[k].scaled(dk, rotation(dim, rng), c)
            for k, dk, c in zip(pick, d, pk.positions)]


def contract_clusters(sample, cs: ClusterSet, porosity: float, relax_steps: int = 300,
                      max_factor: float = 0.95) -> float:
    """Densify a box sample of clusters: move every cluster rigidly (its elements
    keep their places in it, so its bonds stay unloaded) and the walls towards the
    centre, at most ``1 - max_factor`` of the size per increment, ``relax_steps``
    steps after each, until the box porosity (of the elements) is ``porosity``."""
    w, sp = sample.world, sample.specimen
    if sp.kind != "box":
        raise ValueError("contract_clusters: a box specimen is needed")
    from ..generate.psd import solid_volume

    target = solid_volume(w.radii, w.dim) / (1.0 - porosity)
    scale = (target / sp.volume()) ** (1.0 / w.dim)
    if scale >= 1.0:
        return sample.porosity()
    steps = max(1, math.ceil(math.log(scale) / math.log(max_factor)))
    per = scale ** (1.0 / steps)
    for _ in range(steps):
        centre = sp.centre()
        x = w.positions
        for ids in cs.members:
            c = x[ids].mean(0)
            x[ids] += (centre + (c - centre) * per) - c
        w.positions = x
        lo, hi = sp.bounds()
        sp.place(centre + (lo - centre) * per, centre + (hi - centre) * per)
        w.run(steps=relax_steps)
    sample.servo.update_particles()
    return sample.porosity()


# ---------------------------------------------------------------------- from a case
def templates_from_spec(spec: dict, dim: int, rng) -> list:
    """The templates of a case's ``cluster`` section (kind, elements, templates,
    jitter, aspect, vertices): ``templates`` generated ones, or the one compact shape."""
    options = {"jitter": spec["jitter"], "aspect": spec["aspect"], "vertices": spec["vertices"]}
    count = spec["templates"] if spec["kind"] in ("ellipse", "polygon") else 1
    return [template(spec["kind"], dim, n=spec["elements"], rng=rng, **options) for _ in range(count)]


def bond_law_from_spec(bond: dict, spec: dict) -> BondLaw:
    """The :class:`BondLaw` of a case's ``bond`` section for the clusters of ``spec``;
    an unset ``gap`` bonds the neighbours the jitter moved apart (up to
    2 j / (1 - j) of the smaller radius, :func:`aggregate`)."""
    bond = dict(bond)
    if bond.get("gap") is None:
        j = spec["jitter"] if spec["kind"] in ("ellipse", "polygon") else 0.0
        bond["gap"] = 2.5 * j / (1.0 - j) + 1e-6
    return BondLaw(**bond)


def broken_state(world, cs: ClusterSet) -> np.ndarray:
    """Each particle's state, by id: 0 in an intact cluster, 1 in a fragment of a
    broken one, 2 an element on its own; 0 outside the clusters."""
    labels = fragments(world, cs)
    n = world.n
    owner = _cluster_of(cs, n)
    ids = np.flatnonzero(labels >= 0)
    size = np.bincount(labels[ids], minlength=n)          # elements per fragment
    nfrag = np.zeros(cs.n, np.int64)
    for k, m in enumerate(cs.members):
        nfrag[k] = len(np.unique(labels[m]))
    out = np.zeros(n)
    out[ids] = np.where(nfrag[owner[ids]] > 1, 1.0, 0.0)
    out[ids[size[labels[ids]] == 1]] = 2.0
    return out


class ClusterWatch:
    """Breakage bookkeeping of a sample's clusters through a test: :meth:`measure`
    (history columns B_g, broken bonds, fragments), :meth:`broken` (snapshot
    colouring, :func:`broken_state`) and :meth:`summary` (the counts, B_g and the
    fragments' grading by mass against the clusters' at the start, on sieves from a
    quarter of the smallest cluster's size to 5 % above the largest's)."""

    def __init__(self, world, cs: ClusterSet, sieves=None):
        from .metrics import sieve_sizes

        self.world, self.cs = world, cs
        now = fragment_sizes(world, cs)["size"]
        # the top sieve 5 % above the largest cluster now: it still holds the clusters as
        # they deform (a bonded cluster's size changes a little under load)
        self.sieves = sieve_sizes(0.5 * 1.05 * now, d_min=0.25 * float(cs.sizes.min())) \
            if sieves is None else np.asarray(sieves, float)
        self.before = fragment_sizes(world, cs, self.sieves)["passing"]

    def measure(self) -> dict:
        b = breakage(self.world, self.cs)
        return {"B_g": b["B_g"], "broken_bonds": int(b["broken_bonds"].sum()),
                "fragments": int(b["fragments"].sum())}

    def broken(self) -> np.ndarray:
        return broken_state(self.world, self.cs)

    def summary(self) -> dict:
        b = breakage(self.world, self.cs)
        f = fragment_sizes(self.world, self.cs, self.sieves)
        return {"B_g": b["B_g"], "clusters": self.cs.n, "broken_clusters": int(b["broken"].sum()),
                "bonds": int(b["bonds"].sum()), "broken_bonds": int(b["broken_bonds"].sum()),
                "fraction_broken_bonds": b["fraction_broken_bonds"],
                "fragments": int(len(f["mass"])), "loose_elements": int(np.sum(f["elements"] == 1)),
                "psd": {"sieves": self.sieves, "before": self.before, "after": f["passing"]}}


def random_box_cluster_sample(templates: list, law: BondLaw, psd, lo, hi, porosity: float, rng,
                              material: dict, wall_material: dict | None = None, *,
                              local_damping: float = 0.7, dt_safety: float = 0.2,
                              arch: str | None = None, margin: float = 0.5,
                              contact: str = "linear"):
    """A box sample of bonded clusters (a :class:`tidem.generate.prep.Sample` with
    ``clusters``, their :class:`ClusterSet`): ``psd`` gives the clusters'
    circumscribed radii, :func:`cluster_packing` places them at full size and random
    orientations in the box ``lo``..``hi`` enlarged about its centre until their
    circles fit loosely (as :func:`tidem.generate.prep.random_box_clump_sample`),
    each filled with a template and bonded within by ``law``.  Densify it with
    :func:`contract_clusters` (clusters cannot grow); the other arguments are
    :func:`tidem.generate.prep.box_sample`'s."""
    from ..generate import prep
    from ..lab.servo import Servo
    from ..lab.specimen import BoxSpecimen

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim = len(lo)
    # the solid fraction of a template's circumscribed circle (sphere), size 1
    fill = float(np.mean([np.sum(t.radii ** dim) / 0.5 ** dim for t in templates]))
    c = 0.5 * (lo + hi)
    k = prep._loose_scale(porosity, dim, fill ** (-1.0 / dim))
    big_lo, big_hi = c + (lo - c) * k, c + (hi - c) * k
    placed = cluster_packing(templates, psd, big_lo, big_hi, rng,
                             porosity=1.0 - (1.0 - porosity) / (k ** dim * fill))
    n = sum(len(r) for _, r in placed)
    r_max = max(float(np.max(r)) for _, r in placed)
    w, name, wname = prep._world(dim, big_lo, big_hi, material, wall_material, local_damping,
                                 dt_safety, arch, r_max, n, margin, contact)
    specimen = BoxSpecimen(w, big_lo, big_hi, material=wname)
    cs = add_clusters(w, placed, material=name, law=law)
    w.enable_servo()   # before the first run: the step kernel is compiled once
    sample = prep.Sample(world=w, specimen=specimen, servo=Servo(specimen), material=name,
                         friction=w.materials[w.material_id(name)]["friction"])
    sample.clusters = cs
    return sample
