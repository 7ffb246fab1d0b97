"""Sample preparation for lab tests: place, densify, consolidate.

1. Place particles in a specimen (:func:`box_sample`, :func:`cylinder_sample`, or
   the random ones built on :mod:`tidem.generate.packing`).
2. Densify to a target porosity or void ratio, either by radius expansion (grow
   every radius in increments of at most 5 %, relaxing between them: the plan of
   :class:`tidem.cases.GrowthPlan`) or by contraction of the generated cloud
   (seed 003 §2.3: generate in a larger container, scale the particle positions
   and the walls towards the centre in increments; for a cylinder, generate in
   a cuboid of the same height and volume and map it into the cylinder,
   :func:`cuboid_to_cylinder`).
3. Consolidate isotropically to the confining stress by servo until every wall
   holds it within 0.5 % (seed 003 §2.3).

Clumped samples (rigid clumps of pebbles, :mod:`tidem.generate.clumps`) follow
the same steps: :func:`random_box_clump_sample` places them at full size by their
bounding spheres, contraction densifies them (their centres of mass move, the
clumps keep their size) and the servo consolidates them; porosity and CN count
grains (a clump's union of pebbles once, contacts between different grains).

Friction is switched off (dense recipe) or kept (loose recipe) while densifying
and consolidating, and restored afterwards (``World.set_material``); the
restored sample is consolidated again at the same stress.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ..cases import GROWTH_MAX_FACTOR, GROWTH_RELAX_STEPS, GrowthPlan
from .packing import porosity as porosity_from_void_ratio
from .packing import random_box, random_cylinder

RELAX_STEPS = GROWTH_RELAX_STEPS


@dataclass(frozen=True)
class Recipe:
    """How a sample is densified: ``friction`` of the particles while densifying
    and consolidating (None keeps the material's own)."""

    name: str
    friction: float | None


RECIPES = {"dense": Recipe("dense", 0.0), "loose": Recipe("loose", None)}


@contextmanager
def recipe_friction(world, material: str, recipe: "Recipe | str", restore: float | None = None):
    """``with``: ``material`` has the recipe's friction (dense: none; loose: its
    own) inside, and after it ``restore`` (default: the friction it had)."""
    rec = RECIPES[recipe] if isinstance(recipe, str) else recipe
    saved = world.materials[world.material_id(material)]["friction"] if restore is None else restore
    if rec.friction is not None:
        world.set_material(material, friction=rec.friction)
    try:
        yield rec
    finally:
        if rec.friction is not None:
            world.set_material(material, friction=saved)


@dataclass
class Sample:
    """Particles in a specimen, ready for a lab test.

    ``world`` (gravity off), ``specimen`` (its walls), ``servo`` (a
    :class:`tidem.lab.servo.Servo` on the specimen), ``material`` (the particles'
    material name), ``friction`` (its friction, restored after preparation),
    ``report`` (what preparation achieved), ``growth`` (radius-expansion factor a
    random placement still asks for)."""

    world: object
    specimen: object
    servo: object
    material: str
    friction: float
    report: dict = field(default_factory=dict)
    growth: float = 1.0

    def porosity(self) -> float:
        return 1.0 - _solid_volume(self.world) / self.specimen.volume()

    def measure(self) -> dict:
        from ..lab.measures import packing_state

        return packing_state(self.world, self.specimen.volume())

    def save(self) -> dict:
        """Particles, contacts, walls (positions and velocities), servo targets and
        the clock: :meth:`restore` returns to this point (calibration sweeps reuse
        one World instead of compiling a new one)."""
        w = self.world
        return {"world": w.state(), "velocities": [np.array(s["velocity"]) for s in w.wall_specs],
                "radial": [s.get("radial_velocity", 0.0) for s in w.wall_specs],
                "targets": dict(self.servo.targets), "caps": dict(self.servo.caps),
                "groups": dict(self.servo.groups),
                "friction": {m["name"]: m["friction"] for m in w.materials},
                "growth": self.growth}

    def restore(self, saved: dict):
        w, servo = self.world, self.servo
        for k in list(servo.targets):
            servo.release(k)
        w.load_state(saved["world"])
        for name, mu in saved["friction"].items():
            if w.materials[w.material_id(name)]["friction"] != mu:
                w.set_material(name, friction=mu)
        for k, (v, vr) in enumerate(zip(saved["velocities"], saved["radial"])):
            w.set_wall_velocity(k, v, vr)
        for k, stress in saved["targets"].items():
            servo.targets[k] = stress
            servo.caps[k] = saved["caps"][k]
            servo.groups[k] = saved["groups"][k]
        self.growth = saved["growth"]
        servo.update_particles()
        servo.refresh()


# ---------------------------------------------------------------------- building samples
def _world(dim, lo, hi, material, wall_material, local_damping, dt_safety, arch, max_radius,
           n, margin, contact="linear"):
    from ..core.world import World

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pad = margin * float(np.max(hi - lo))
    w = World(dim=dim, domain=(lo - pad, hi + pad), gravity=np.zeros(dim),
              local_damping=local_damping, dt_safety=dt_safety, arch=arch, capacity=max(16, n),
              max_radius=max_radius, contact=contact)
    mat = dict(material)
    name = mat.pop("name", "grain")
    w.add_material(name, **mat)
    wmat = {"density": mat["density"], "kn": mat.get("kn", 1e6), "friction": 0.0}
    if "damping_ratio" in mat:
        wmat["damping_ratio"] = mat["damping_ratio"]
    if "restitution" in mat:
        wmat["restitution"] = mat["restitution"]
    if mat.get("stiffness") == "modulus":
        wmat.update(stiffness="modulus", modulus=mat["modulus"],
                    stiffness_ratio=mat.get("stiffness_ratio", 1.0))
    wmat.update(dict(wall_material or {}))
    wname = wmat.pop("name", "wall")
    w.add_material(wname, **wmat)
    return w, name, wname


def _finish(w, specimen, name, positions, radii, clumps=None, orientation_seed=None):
    """Add the particles (or the clumps of a ClumpPacking) and the servo."""
    from ..lab.servo import Servo

    if clumps is None:
        w.add_particles(positions, radii, material=name)
    else:
        w.add_clumps(clumps.template, clumps.positions, scale=clumps.scales, material=name,
                     seed=orientation_seed)
    w.enable_servo()   # before the first run: the step kernel is compiled once
    return Sample(world=w, specimen=specimen, servo=Servo(specimen), material=name,
                  friction=w.materials[w.material_id(name)]["friction"])


def box_sample(positions, radii, lo, hi, material: dict, wall_material: dict | None = None, *,
               local_damping: float = 0.7, dt_safety: float = 0.2, arch: str | None = None,
               max_radius: float | None = None, axial_axis: int | None = None,
               margin: float = 0.5, contact: str = "linear") -> Sample:
    """Particles in an axis-aligned box of planes (2D: lines), gravity off.

    ``material``: keyword arguments of ``World.add_material`` plus ``name``
    (default "grain").  ``wall_material``: the walls' (default: the particles'
    stiffness, no friction: frictionless platens and side walls).  ``margin``:
    the domain extends this fraction of the box size beyond it.  ``contact``: the
    World's contact law (e.g. "rolling", whose ``rolling_friction`` may be 0 while
    preparing, seed 003 §2.3)."""
    from ..lab.specimen import BoxSpecimen

    x = np.asarray(positions, float)
    r = np.broadcast_to(np.asarray(radii, float), (len(x),))
    w, name, wname = _world(x.shape[1], lo, hi, material, wall_material, local_damping,
                            dt_safety, arch, max_radius, len(x), margin, contact)
    specimen = BoxSpecimen(w, lo, hi, material=wname, axial_axis=axial_axis)
    return _finish(w, specimen, name, x, r)


def cylinder_sample(positions, radii, base_center, radius: float, height: float, material: dict,
                    wall_material: dict | None = None, *, local_damping: float = 0.7,
                    dt_safety: float = 0.2, arch: str | None = None,
                    max_radius: float | None = None, margin: float = 0.5,
                    contact: str = "linear") -> Sample:
    """Spheres in a cylinder (axis z) between two platens, gravity off (``contact``:
    as :func:`box_sample`)."""
    from ..lab.specimen import CylinderSpecimen

    c = np.asarray(base_center, float)
    lo = c - np.array([radius, radius, 0.0])
    hi = c + np.array([radius, radius, height])
    x = np.asarray(positions, float)
    r = np.broadcast_to(np.asarray(radii, float), (len(x),))
    w, name, wname = _world(3, lo, hi, material, wall_material, local_damping, dt_safety, arch,
                            max_radius, len(x), margin, contact)
    specimen = CylinderSpecimen(w, c, radius, height, material=wname)
    return _finish(w, specimen, name, x, r)


def _loose_scale(porosity: float, dim: int, bounding: float = 1.0) -> float:
    """Linear factor of a container in which the solid of ``porosity`` is loose
    enough to be placed directly (tidem.generate.packing's insertion fraction);
    ``bounding``: the placed spheres' radius over the grains' equivalent radius
    (clumps are placed by their bounding spheres)."""
    from .packing import DEFAULT_INSERTION_FRACTION

    fraction = (1.0 - porosity) * bounding**dim
    return max(1.0, (fraction / DEFAULT_INSERTION_FRACTION[dim]) ** (1.0 / dim))


def random_box_sample(psd, lo, hi, porosity: float, rng, material: dict,
                      method: str = "expansion", **kwargs) -> Sample:
    """A random packing of the solid volume that gives ``porosity`` in the box.

    ``method="expansion"``: placed with shrunk radii (tidem.generate.packing.random_box);
    ``Sample.growth`` is the radius expansion still due (:func:`densify`).
    ``"contraction"``: placed at full size in a box enlarged about its centre
    until loose enough; :func:`densify` with ``method="contraction"`` then
    contracts it to ``lo``..``hi``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if method == "contraction":
        c = 0.5 * (lo + hi)
        k = _loose_scale(porosity, len(lo))
        big_lo, big_hi = c + (lo - c) * k, c + (hi - c) * k
        pk = random_box(big_lo, big_hi, psd, rng,
                        porosity=1.0 - (1.0 - porosity) / k ** len(lo))
        s = box_sample(pk.positions, pk.radii, big_lo, big_hi, material, **kwargs)
        s.growth = pk.radius_expansion
        return s
    if method != "expansion":
        raise ValueError(f"method {method!r} is not one of expansion, contraction")
    pk = random_box(lo, hi, psd, rng, porosity=porosity)
    kwargs.setdefault("max_radius", float(np.max(pk.radii)) * pk.radius_expansion)
    s = box_sample(pk.positions, pk.radii, lo, hi, material, **kwargs)
    s.growth = pk.radius_expansion
    return s


def clump_box_sample(packing, lo, hi, material: dict, wall_material: dict | None = None, *,
                     orientation_seed: int | None = None, local_damping: float = 0.7,
                     dt_safety: float = 0.2, arch: str | None = None,
                     axial_axis: int | None = None, margin: float = 0.5,
                     contact: str = "linear") -> Sample:
    """:func:`box_sample` for the clumps of a
    :class:`tidem.generate.packing.ClumpPacking` (``World.add_clumps``, orientations
    drawn from ``orientation_seed``); the other arguments as :func:`box_sample`."""
    from ..lab.specimen import BoxSpecimen

    n_pebbles = len(packing) * packing.template.n_pebbles
    w, name, wname = _world(packing.dim, lo, hi, material, wall_material, local_damping,
                            dt_safety, arch, packing.pebble_radius_max, n_pebbles, margin, contact)
    specimen = BoxSpecimen(w, lo, hi, material=wname, axial_axis=axial_axis)
    return _finish(w, specimen, name, None, None, clumps=packing, orientation_seed=orientation_seed)


def random_box_clump_sample(template, psd, lo, hi, porosity: float, rng, material: dict,
                            **kwargs) -> Sample:
    """Clumps of ``template`` whose solid volume gives ``porosity`` in the box
    ``lo``..``hi``; ``psd``: their equivalent radii (of the disk, 3D sphere, of a
    clump's area, volume).  Placed at full size and random orientations
    (tidem.generate.packing.random_box_clumps: their bounding spheres by random
    sequential insertion) in the box enlarged about its centre until they fit
    loosely, as :func:`random_box_sample`'s contraction method:
    :func:`densify` / :func:`prepare` with ``method="contraction"`` contract it to
    ``lo``..``hi`` (clumps cannot grow, so there is no radius expansion).
    ``kwargs``: those of :func:`clump_box_sample`."""
    from .packing import random_box_clumps

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = 0.5 * (lo + hi)
    k = _loose_scale(porosity, len(lo), template.bounding_radius / template.equivalent_radius())
    big_lo, big_hi = c + (lo - c) * k, c + (hi - c) * k
    pk = random_box_clumps(big_lo, big_hi, template, psd, rng,
                           porosity=1.0 - (1.0 - porosity) / k ** len(lo))
    kwargs.setdefault("orientation_seed", int(rng.integers(2**31 - 1)))
    return clump_box_sample(pk, big_lo, big_hi, material, **kwargs)


def cuboid_to_cylinder(positions, base_center, radius: float) -> np.ndarray:
    """Map centres placed in the square prism of the same height and volume as a
    cylinder (side ``radius sqrt(pi)``, centred on its axis) into the cylinder,
    by an equal-area square-to-disk map of the lateral coordinates (Shirley &
    Chiu 1997), so the porosity is kept on average (seed 003 §2.3: "generated
    in a cuboid ... and contracted into the cylinder by scaling their locations")."""
    x = np.array(positions, float)
    c = np.asarray(base_center, float)
    half = 0.5 * radius * math.sqrt(math.pi)
    a = (x[:, 0] - c[0]) / half          # in [-1, 1]
    b = (x[:, 1] - c[1]) / half
    rho = np.where(np.abs(a) > np.abs(b), a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(np.abs(a) > np.abs(b), (math.pi / 4) * b / a,
                       math.pi / 2 - (math.pi / 4) * a / b)
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    x[:, 0] = c[0] + radius * rho * np.cos(phi)
    x[:, 1] = c[1] + radius * rho * np.sin(phi)
    return x


def random_cylinder_sample(psd, base_center, radius: float, height: float, porosity: float, rng,
                           material: dict, method: str = "expansion", **kwargs) -> Sample:
    """A random packing in a cylinder of the solid volume that gives ``porosity``.

    ``method="expansion"``: tidem.generate.packing.random_cylinder with shrunk
    radii; ``Sample.growth`` is the radius expansion still due.
    ``"contraction"`` (seed 003 §2.3): placed in the cuboid of the same height and
    volume as a cylinder enlarged until the cloud is loose enough, mapped into that
    cylinder (:func:`cuboid_to_cylinder`); :func:`densify` with
    ``method="contraction"`` then contracts it to ``radius`` x ``height``."""
    c = np.asarray(base_center, float)
    if method == "expansion":
        pk = random_cylinder(c, radius, height, psd, rng, porosity=porosity)
        kwargs.setdefault("max_radius", float(np.max(pk.radii)) * pk.radius_expansion)
        s = cylinder_sample(pk.positions, pk.radii, c, radius, height, material, **kwargs)
        s.growth = pk.radius_expansion
        return s
    if method != "contraction":
        raise ValueError(f"method {method!r} is not one of expansion, contraction")
    k = _loose_scale(porosity, 3)
    big_r, big_h = radius * k, height * k
    base = c - np.array([0.0, 0.0, 0.5 * (big_h - height)])
    half = 0.5 * big_r * math.sqrt(math.pi)
    lo = base - np.array([half, half, 0.0])
    pk = random_box(lo, lo + np.array([2 * half, 2 * half, big_h]), psd, rng,
                    porosity=1.0 - (1.0 - porosity) / k**3)
    # every mapped centre lies inside the cylinder; those near it overlap the wall
    # and are pushed in when the sample relaxes
    x = cuboid_to_cylinder(pk.positions, base, big_r)
    s = cylinder_sample(x, pk.radii, base, big_r, big_h, material, **kwargs)
    s.growth = pk.radius_expansion
    return s


# ---------------------------------------------------------------------- densifying
def expansion_factor(sample: Sample, porosity: float) -> float:
    """Radius factor that brings the specimen to ``porosity`` (volume ~ r^dim)."""
    w = sample.world
    vs = _solid_volume(w)
    return ((1.0 - porosity) * sample.specimen.volume() / vs) ** (1.0 / w.dim)


def expand_radii(sample: Sample, factor: float, relax_steps: int = RELAX_STEPS) -> float:
    """Radius expansion: grow every radius by ``factor`` in increments of at
    most 5 %, each followed by ``relax_steps`` steps (tidem.cases.GrowthPlan);
    returns the porosity reached."""
    w = sample.world
    if w.n_clumps and factor != 1.0:
        raise ValueError("radius expansion: clumps cannot grow; densify a clumped sample by "
                         "contraction (method='contraction')")
    grow_radii(w, factor, relax_steps)
    sample.servo.update_particles()
    return sample.porosity()


def _solid_volume(world) -> float:
    """Solid volume of the grains (a clump's union of pebbles counted once)."""
    from ..lab.measures import solid_volume_of

    return solid_volume_of(world)


def _scale_positions(world, centre, factor: float):
    """Move every grain's centre towards ``centre`` by ``factor``: free particles
    and the centres of mass of clumps (which carry their pebbles, unscaled)."""
    world.positions = centre + (world.positions - centre) * factor
    if world.n_clumps:
        world.clump_positions = centre + (world.clump_positions - centre) * factor


def grow_radii(world, factor: float, relax_steps: int = RELAX_STEPS):
    """The radius expansion of :func:`expand_radii` on a bare World (no
    specimen: a periodic cell)."""
    plan = GrowthPlan.for_factor(factor) if factor > 1.0 else None
    if factor < 1.0:   # shrinking needs no relaxing: one go
        world.set_radii(world.radii * factor)
    elif plan is not None and plan.increments:
        for _ in range(plan.increments):
            world.set_radii(world.radii * plan.per_increment)
            world.run(steps=relax_steps)


def contract(sample: Sample, porosity: float, relax_steps: int = RELAX_STEPS) -> float:
    """Contraction of the cloud (seed 003 §2.3): scale the particle positions
    (clumps: their centres of mass) and the walls towards the specimen's centre,
    in increments of at most 5 % of the size with ``relax_steps`` steps after
    each, until the specimen's porosity is ``porosity``; returns the porosity
    reached."""
    w, sp = sample.world, sample.specimen
    vs = _solid_volume(w)
    target_volume = vs / (1.0 - porosity)
    scale = (target_volume / sp.volume()) ** (1.0 / w.dim)
    if scale >= 1.0:
        return sample.porosity()
    increments = max(1, math.ceil(math.log(scale) / math.log(1.0 / GROWTH_MAX_FACTOR)))
    per = scale ** (1.0 / increments)
    for _ in range(increments):
        centre = sp.centre()
        _scale_positions(w, centre, per)
        if sp.kind == "box":
            lo, hi = sp.bounds()
            sp.place(centre + (lo - centre) * per, centre + (hi - centre) * per)
        else:
            lo, hi = sp.bounds()
            sp.place(sp.radius() * per, centre[2] + (lo[2] - centre[2]) * per,
                     centre[2] + (hi[2] - centre[2]) * per)
        w.run(steps=relax_steps)
    sample.servo.update_particles()
    return sample.porosity()


def densify(sample: Sample, porosity: float | None = None, void_ratio: float | None = None,
            method: str = "expansion", relax_steps: int = RELAX_STEPS) -> float:
    """Bring the specimen to a porosity (or void ratio) by radius expansion or by
    contraction; returns the porosity reached.  A random sample's pending
    growth (``Sample.growth``) is what expansion applies when no target is given."""
    if porosity is not None and void_ratio is not None:
        raise ValueError("give porosity or void_ratio, not both")
    if void_ratio is not None:
        porosity = porosity_from_void_ratio(void_ratio)
    if porosity is not None and not 0.0 < porosity < 1.0:
        raise ValueError(f"target porosity must be in (0, 1), got {porosity}")
    if method == "expansion":
        factor = sample.growth if porosity is None else expansion_factor(sample, porosity)
        n = expand_radii(sample, factor, relax_steps)
        sample.growth = 1.0
        return n
    if method == "contraction":
        if porosity is None:
            raise ValueError("contraction needs a target porosity or void ratio")
        return contract(sample, porosity, relax_steps)
    raise ValueError(f"method {method!r} is not one of expansion, contraction")


# ---------------------------------------------------------------------- consolidating
def consolidate(sample: Sample, stress: float, tol: float = 0.005, hold_checks: int = 5,
                check_every: int = 50, max_steps: int = 200_000, out_dir=None,
                unbalanced: float | None = None) -> dict:
    """Isotropic consolidation by servo to ``stress`` [Pa]: every wall holds it
    within ``tol`` for ``hold_checks`` checks in a row (and, with ``unbalanced``,
    the packing's unbalanced force ratio is below that:
    :func:`tidem.lab.protocol.consolidation_phase`); the walls stay under
    servo control afterwards.  Returns the report (also in ``sample.report``)."""
    from ..lab.protocol import LabTest, consolidation_phase

    phase = consolidation_phase(stress, tol=tol, hold_checks=hold_checks, max_steps=max_steps,
                                unbalanced=unbalanced)
    start = sample.world.step_count
    LabTest(sample, phases=[phase], check_every=check_every, history_every=10 * check_every,
            snapshots=out_dir is not None).run(out_dir)
    return _report(sample, stress, sample.world.step_count - start)


def _report(sample: Sample, stress: float, steps: int) -> dict:
    st = sample.measure()
    sv = sample.servo
    s = sv.stresses()
    rep = {"stress": stress, "steps": steps, "porosity": st["porosity"],
           "void_ratio": st["void_ratio"], "CN": st["CN"], "CN_eff": st["CN_eff"],
           "porosity_eff": st["porosity_eff"], "deviation": sv.deviation(),
           "wall_stress": {name: float(s[k]) for name, k in sample.specimen.walls.items()},
           "lengths": sample.specimen.lengths().tolist()}
    sample.report.update(rep)
    return rep


def prepare(sample: Sample, stress: float, porosity: float | None = None,
            void_ratio: float | None = None, method: str = "expansion",
            recipe: str | Recipe = "dense", tol: float = 0.005,
            relax_steps: int = RELAX_STEPS, max_steps: int = 200_000,
            unbalanced: float | None = None) -> dict:
    """Densify (``method``, to ``porosity`` / ``void_ratio`` or the sample's
    pending growth) with the recipe's friction, consolidate to ``stress``,
    restore the material's friction and consolidate again (each, with
    ``unbalanced``, until in equilibrium too: :func:`consolidate`).  Returns the
    report: porosity, void ratio, CN, CN_eff, effective porosity, wall stresses."""
    rec = RECIPES[recipe] if isinstance(recipe, str) else recipe
    with recipe_friction(sample.world, sample.material, rec, restore=sample.friction):
        reached = densify(sample, porosity, void_ratio, method, relax_steps)
        consolidate(sample, stress, tol=tol, max_steps=max_steps, unbalanced=unbalanced)
    report = consolidate(sample, stress, tol=tol, max_steps=max_steps, unbalanced=unbalanced)
    report.update(recipe=rec.name, method=method, densified_porosity=reached)
    sample.report.update(report)
    return report
