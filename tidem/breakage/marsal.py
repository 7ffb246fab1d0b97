"""Calibration of crushable clusters on Marsal's crushing law (seed 004 eq. 1):

    P = eta d^lambda,    lambda between 1.2 and 1.8 (Marsal 1973),

the crushing load P [N] of a stone of size d [m] (Marsal: three stones of 2.5, 5 and
10 cm between steel plates).

Why the bond strength must scale with size: clusters of one template at two sizes
are geometrically similar, and with stiffness that keeps their strains alike (2D:
contact kn in N/m, bond ``kn = E_b / (R1 + R2)``) the load that breaks them is a
stress times an area, ``P = k sigma_c(d) d^e`` with ``e = 2`` for spheres and for
disks taken as slabs as thick as they are wide (``thickness="size"``), ``e = 1``
for disks per metre of thickness.  So bonds of strength
``sigma_c(d) = sigma_ref (d / d_ref)^beta`` give ``lambda = e + beta``: Marsal's
lambda < 2 is a strength that falls with size, ``beta = lambda - 2`` (spheres, slabs).

:func:`calibrate` starts from that ``beta`` and the given ``sigma_ref``, crushes the
clusters at every size (:func:`crush_clusters`, one World restored between
rounds), fits ``eta``, ``lambda`` (:func:`fit_marsal`, least squares in log-log)
and corrects ``beta += lambda_target - lambda_fit`` and ``sigma_ref *=
P_target(d_ref) / P_fit(d_ref)`` (exact where P is proportional to sigma_c) until
both agree within the tolerances; :func:`write_material` saves the calibrated bond
law with the contact material.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import clusters as C

__all__ = ["MarsalLaw", "fit_marsal", "size_exponent_for", "CrushingBatch", "crushing_batch",
           "crush_clusters", "calibrate", "write_material", "read_material"]


@dataclass
class MarsalLaw:
    """``P = eta d^exponent`` (P in N, d in m); ``r2`` of the fit that gave it."""

    eta: float
    exponent: float
    r2: float | None = None

    def __post_init__(self):
        if not (self.eta > 0 and math.isfinite(self.eta)):
            raise ValueError(f"MarsalLaw: eta must be > 0, got {self.eta}")
        if not math.isfinite(self.exponent):
            raise ValueError(f"MarsalLaw: exponent must be finite, got {self.exponent}")

    def load(self, d):
        return self.eta * np.asarray(d, float) ** self.exponent

    def as_dict(self) -> dict:
        out = {"eta": float(self.eta), "exponent": float(self.exponent)}
        if self.r2 is not None:
            out["r2"] = float(self.r2)
        return out


def fit_marsal(sizes, loads) -> MarsalLaw:
    """Least-squares fit of ``log P = log eta + lambda log d`` over every specimen."""
    d, p = np.asarray(sizes, float).ravel(), np.asarray(loads, float).ravel()
    if d.shape != p.shape:
        raise ValueError(f"fit_marsal: {d.size} sizes and {p.size} loads")
    if np.any(d <= 0) or np.any(p <= 0):
        raise ValueError("fit_marsal: sizes and loads must be > 0")
    if len(np.unique(d)) < 2:
        raise ValueError("fit_marsal: at least two sizes are needed")
    x, y = np.log(d), np.log(p)
    slope, intercept = np.polyfit(x, y, 1)
    res = y - (intercept + slope * x)
    tot = y - y.mean()
    r2 = 1.0 - float(res @ res) / float(tot @ tot) if float(tot @ tot) > 0 else 1.0
    return MarsalLaw(float(math.exp(intercept)), float(slope), r2)


def size_exponent_for(exponent: float, dim: int, thickness=None) -> float:
    """beta of ``sigma_c ~ d^beta`` that similar clusters need for ``P ~ d^exponent``."""
    e = 1.0 if (dim == 2 and thickness != "size") else 2.0
    return float(exponent) - e


# ---------------------------------------------------------------------- crushing
@dataclass
class CrushingBatch:
    """Clusters laid out for crushing in one World: ``world``, ``clusters``
    (:class:`tidem.breakage.clusters.ClusterSet`), ``test``
    (:class:`tidem.lab.crushing.CrushingTest`) and ``saved`` (the state before
    loading, which every round restores)."""

    world: object
    clusters: C.ClusterSet
    test: object
    saved: dict
    layout: object = None
    rounds: int = 0
    extras: dict = field(default_factory=dict)

    def destroy(self):
        self.world.destroy()


def crushing_batch(templates, sizes, law: C.BondLaw, material: dict, dim: int = 2,
                   per_size: int = 1, rotate: bool = False, rng=None, speed_ratio: float = 2e-4,
                   criterion=None, thickness=None, arch=None, local_damping: float = 0.7,
                   dt_safety: float = 0.2, platen_material: dict | None = None,
                   sample_every: int = 20, max_strain: float = 0.5, three_stones: bool = False,
                   after_crush: float = 0.0):
    """A World holding ``per_size`` clusters of every size (templates taken in turn,
    turned at random with ``rotate``), each between its own platens, ready to crush.

    ``material``: ``World.add_material`` keywords with ``name`` and ``density``;
    ``platen_material``: the platens' (default: the clusters').  ``three_stones``:
    Marsal's test, three clusters of one size side by side under one pair of platens,
    the load given per stone.  2D ``thickness``: see :class:`tidem.lab.crushing.CrushingTest`."""
    from ..core import World
    from ..generate.psd import as_rng
    from ..lab.crushing import CrushingTest, arrange

    rng = as_rng(rng)
    templates = list(templates) if isinstance(templates, (list, tuple)) else [templates]
    if not templates:
        raise ValueError("crushing_batch: no templates")
    for t in templates:
        if t.dim != dim:
            raise ValueError(f"crushing_batch: template {t.name} is {t.dim}D, the batch {dim}D")
    sizes = np.asarray(sizes, float).ravel()
    if not len(sizes) or np.any(sizes <= 0):
        raise ValueError(f"crushing_batch: sizes must be > 0, got {sizes.tolist()}")
    if not (isinstance(per_size, (int, np.integer)) and per_size >= 1):
        raise ValueError(f"crushing_batch: per_size must be a whole number >= 1, got {per_size}")
    bodies = 3 if three_stones else 1
    specs, k = [], 0
    for d in sizes:
        for _ in range(per_size):
            parts = []
            for _ in range(bodies):
                rot = C.rotation(dim, rng) if rotate else None
                parts.append(templates[k % len(templates)].scaled(d, rot))
                k += 1
            specs.append(parts if three_stones else parts[0])
    layout = arrange(specs, dim, station_tolerance=None)     # each its own platens
    w = World(dim=dim, domain=layout.domain, gravity=np.zeros(dim), local_damping=local_damping,
              dt_safety=dt_safety, arch=arch)
    props = dict(material)
    name = props.pop("name", "rock")
    w.add_material(name, **props)
    platen = 0
    if platen_material is not None:
        props = dict(platen_material)
        platen = w.add_material(props.pop("name", "platen"), **props)
    # the parts of each specimen as separate clusters (bonded within, never across)
    bodies_xr = []
    for x, r, counts in zip(layout.positions, layout.radii, layout.parts):
        cuts = np.cumsum(counts)[:-1]
        bodies_xr.extend(zip(np.split(x, cuts), np.split(r, cuts)))
    cs = C.add_clusters(w, bodies_xr, material=0, law=law)
    members = [np.concatenate(cs.members[s * bodies:(s + 1) * bodies]) for s in range(len(specs))]
    test = CrushingTest(w, members, layout=layout, speed_ratio=speed_ratio, criterion=criterion,
                        members=bodies, thickness=thickness, platen_material=platen,
                        sample_every=sample_every, max_strain=max_strain, after_crush=after_crush)
    if thickness == "size":     # the size of a stone, not of the three side by side
        test.thickness = np.repeat(sizes, per_size)
    return CrushingBatch(w, cs, test, w.state(), layout)


def crush_clusters(batch: CrushingBatch, law: C.BondLaw | None = None, out=None,
                   plot: bool = False) -> dict:
    """Crush the batch's clusters (bonds of ``law``; None: as they are) from its
    saved state; returns ``sizes``, ``loads`` (crushing loads), ``crushed``,
    ``breakage`` (per cluster, :func:`tidem.breakage.clusters.breakage`), ``summary``."""
    w = batch.world
    if batch.rounds:
        w.load_state(batch.saved)
        batch.test.reset()
    if law is not None:
        C.set_strength(w, batch.clusters, law)
    summary = batch.test.run(out=out, plot=plot)
    batch.rounds += 1
    res = batch.test.results()
    return {"sizes": res["size"] if batch.test.members.max() == 1 else _stone_sizes(batch),
            "loads": res["crushing_load"], "crushed": res["crushed"],
            "breakage": C.breakage(w, batch.clusters), "summary": summary}


def _stone_sizes(batch: CrushingBatch) -> np.ndarray:
    """Three-stone specimens: the size of one stone (the first of each)."""
    b = int(batch.test.members.max())
    return batch.clusters.sizes[::b].copy()


# ---------------------------------------------------------------------- calibration
def calibrate(target: MarsalLaw, templates, sizes, law: C.BondLaw, material: dict,
              dim: int = 2, thickness=None, tol_exponent: float = 0.02, tol_eta: float = 0.05,
              max_rounds: int = 6, batch: CrushingBatch | None = None, log=None,
              **batch_options) -> dict:
    """Find the bond strength law whose clusters crush on ``target``.

    ``law`` gives the bond stiffness and shape and the first ``tensile_strength``
    (its ``size_exponent`` is replaced by :func:`size_exponent_for`); the other
    keywords go to :func:`crushing_batch` (or pass a ``batch`` to reuse).  Returns
    ``law`` (calibrated), ``fit``, ``target``, ``converged``, ``rounds`` (each
    round's law, fit and loads) and ``sizes`` / ``loads`` of the last round."""
    log = log or (lambda message: None)
    if not (tol_exponent > 0 and tol_eta > 0):
        raise ValueError("calibrate: tolerances must be > 0")
    current = law.with_(size_exponent=size_exponent_for(target.exponent, dim, thickness))
    own = batch is None
    if own:
        batch = crushing_batch(templates, sizes, current, material, dim=dim, thickness=thickness,
                               **batch_options)
    rounds, converged = [], False
    try:
        for k in range(max_rounds):
            res = crush_clusters(batch, current)
            ok = res["loads"] > 0
            if ok.sum() < 2 or len(np.unique(res["sizes"][ok])) < 2:
                raise ValueError("calibrate: fewer than two sizes gave a crushing load")
            fit = fit_marsal(res["sizes"][ok], res["loads"][ok])
            rounds.append({"law": current.as_dict(), "fit": fit.as_dict(),
                           "loads": res["loads"].tolist(), "crushed": res["crushed"].tolist()})
            err_exp = fit.exponent - target.exponent
            err_eta = fit.eta / target.eta - 1.0
            log(f"round {k + 1}: sigma_ref = {current.tensile_strength:.4g} Pa, beta = "
                f"{current.size_exponent:.3f} -> lambda = {fit.exponent:.3f}, eta = {fit.eta:.4g} "
                f"({100 * err_eta:+.1f} %)")
            if abs(err_exp) <= tol_exponent and abs(err_eta) <= tol_eta:
                converged = True
                break
            d0 = current.d_ref
            current = current.with_(
                size_exponent=current.size_exponent - err_exp,
                tensile_strength=current.tensile_strength * float(target.load(d0) / fit.load(d0)))
        return {"law": current, "fit": fit, "target": target, "converged": converged,
                "rounds": rounds, "sizes": res["sizes"], "loads": res["loads"],
                "crushed": res["crushed"], "thickness": thickness, "dim": dim}
    finally:
        if own:
            batch.destroy()


def write_material(path, calibration: dict, material: dict) -> None:
    """The calibrated clusters as a material file (YAML, written atomically): the
    contact ``material``, the ``bond`` law, the Marsal ``target`` and ``fit`` and
    the crushing loads they came from."""
    import yaml

    from ..io import atomic_write_text

    law = calibration["law"]
    doc = {"material": {k: (float(v) if isinstance(v, (int, float, np.floating)) else v)
                        for k, v in material.items()},
           "bond": law.as_dict(),
           "marsal": {"target": calibration["target"].as_dict(), "fit": calibration["fit"].as_dict(),
                      "converged": bool(calibration["converged"]),
                      "dim": int(calibration["dim"]), "thickness": calibration["thickness"],
                      "sizes": np.asarray(calibration["sizes"], float).tolist(),
                      "loads": np.asarray(calibration["loads"], float).tolist()}}
    atomic_write_text(path, "# crushable clusters calibrated on Marsal's law P = eta d^lambda "
                            "(tidem.breakage.marsal)\n" + yaml.safe_dump(doc, sort_keys=False))


def read_material(path) -> tuple:
    """``(material, BondLaw)`` of a file :func:`write_material` wrote."""
    import yaml

    with open(path) as fh:
        doc = yaml.safe_load(fh)
    if not isinstance(doc, dict) or "bond" not in doc or "material" not in doc:
        raise ValueError(f"{path}: not a cluster material file (needs material: and bond:)")
    try:
        law = C.BondLaw(**doc["bond"])
    except TypeError as exc:
        raise ValueError(f"{path}: bond: {exc}") from None
    return doc["material"], law
