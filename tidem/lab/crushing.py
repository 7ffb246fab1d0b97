"""Single-particle crushing test: specimens between two rigid platens closing at a
constant speed (Marsal 1973, seed 004 §2.1).

A *specimen* is any set of particle ids: one sphere, a bonded cluster, a clump, or
Marsal's three stones of about one size loaded together.  Many specimens are
crushed in one run, side by side and apart, so one World (one compilation) gives
the statistics of a whole batch:

* :func:`arrange` lays specimens out in *stations*: specimens of about one height
  in a row, each centred on the platens' mid-plane, every station between its own
  pair of finite platens (2D segments, 3D rectangles) that starts just clear of
  its tallest specimen, so no station waits for another's platens;
* :class:`CrushingTest` adds those platens (or, without a layout, one pair of
  infinite planes around everything), closes them at ``speed`` (each at half of it,
  so a free specimen stays centred), samples each specimen's load from its own
  particle-platen contact forces and stops a station once all of its specimens
  have crushed or it has closed ``max_strain`` of its height.

Crushing load (the criterion, :class:`PeakDrop`): the largest load before the
first *major* drop, a fall of at least ``drop`` (a fraction) below the running
peak once that peak exceeds ``min_load`` and was reached after the platens had
closed ``min_strain`` of the specimen's height (so the first touches of a specimen
settling between them do not count).  The displacement at crushing is the
platen closure beyond the specimen's initial height at that peak.

Quasi-static: the closing speed is given as a fraction ``speed_ratio`` of the
specimen's wave speed ``c = d_e / t_c`` (``d_e`` the median element diameter,
``t_c`` the critical time step of the world, contact and bond springs included);
the summary reports both.  Gravity should be off (``World(gravity=0)``).

Outputs of :meth:`CrushingTest.run` (``out``): ``history.csv`` (long form: step,
time, specimen, station, displacement, force), ``results.csv`` (per specimen: size,
height, crushing load, displacement at crushing, crushed), ``summary.json`` and
``force_displacement.png`` (:func:`tidem.io.plots.plot_force_displacement`).

:func:`run_crushing_case` runs the lab case of ``test: {type: crushing}``: bonded
clusters (:mod:`tidem.breakage.clusters`) at Marsal's sizes, calibrated on his law
when ``test.marsal`` gives it (:mod:`tidem.breakage.marsal`).
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["PeakDrop", "crushing_load", "Station", "Layout", "arrange", "CrushingTest",
           "specimen_height", "specimen_size", "run_crushing_case"]


# ---------------------------------------------------------------------- criterion
@dataclass
class PeakDrop:
    """Crushing = the first fall of the load by ``drop`` (a fraction) below its
    running peak, counted only once that peak exceeds ``min_load`` (N; noise,
    rattling fragments) and came after a platen closure of ``min_strain`` x the
    specimen's height.  The crushing load is that peak."""

    drop: float = 0.3
    min_load: float = 0.0
    min_strain: float = 1e-3

    def __post_init__(self):
        if not 0.0 < self.drop < 1.0:
            raise ValueError(f"PeakDrop: drop must be in (0, 1), got {self.drop}")
        if not self.min_load >= 0.0:
            raise ValueError(f"PeakDrop: min_load must be >= 0, got {self.min_load}")
        if not 0.0 <= self.min_strain < 1.0:
            raise ValueError(f"PeakDrop: min_strain must be in [0, 1), got {self.min_strain}")

    def dropped(self, peak: float, load: float, peak_strain: float = math.inf) -> bool:
        return (peak > self.min_load and peak > 0.0 and peak_strain >= self.min_strain
                and load <= (1.0 - self.drop) * peak)


def crushing_load(displacement, force, criterion: PeakDrop | None = None,
                  height: float | None = None) -> dict:
    """Crushing load of one force-displacement curve by ``criterion``: ``load``,
    ``displacement`` at it, ``index`` of the peak sample and ``crushed`` (False:
    no major drop, the largest load is given).  ``height``: the specimen's, for the
    criterion's ``min_strain`` (None: not applied)."""
    crit = criterion or PeakDrop()
    u = np.asarray(displacement, float)
    f = np.asarray(force, float)
    if u.shape != f.shape or u.ndim != 1 or not len(u):
        raise ValueError(f"crushing_load: displacement {u.shape} and force {f.shape} must be "
                         "1-D arrays of one non-zero length")
    peak, k_peak = -math.inf, 0
    for k, load in enumerate(f):
        if load > peak:
            peak, k_peak = float(load), k
        elif crit.dropped(peak, load, math.inf if height is None else u[k_peak] / height):
            return {"load": peak, "displacement": float(u[k_peak]), "index": k_peak, "crushed": True}
    k_peak = int(np.argmax(f))
    return {"load": float(f[k_peak]), "displacement": float(u[k_peak]), "index": k_peak,
            "crushed": False}


# ---------------------------------------------------------------------- geometry
def specimen_height(x: np.ndarray, r: np.ndarray, axis: int) -> float:
    """Extent of a specimen along the loading axis."""
    return float(np.max(x[:, axis] + r) - np.min(x[:, axis] - r))


def specimen_size(x: np.ndarray, r: np.ndarray) -> float:
    """Size d of a specimen: the diameter of the smallest circle (sphere) about its
    centroid of area (volume) that holds it, as a sieve would pass it roughly."""
    dim = x.shape[1]
    w = r**dim
    c = (x * w[:, None]).sum(0) / w.sum()
    return float(2.0 * np.max(np.linalg.norm(x - c, axis=1) + r))


@dataclass
class Station:
    """Specimens of about one height, in a row between one pair of platens:
    ``members`` (specimen indices), ``lo``/``hi`` (horizontal extent of the row, the
    loading axis left out), ``height`` (tallest member)."""

    members: list
    lo: np.ndarray
    hi: np.ndarray
    height: float


@dataclass
class Layout:
    """Where :func:`arrange` put each specimen: ``positions`` / ``radii`` (one array
    per specimen, in world coordinates), ``parts`` (the element count of each body of
    a specimen, in order: three for Marsal's test), the ``stations`` and a ``domain`` (lo, hi)
    that holds them with room for the platens."""

    positions: list
    radii: list
    parts: list
    stations: list
    domain: tuple
    axis: int
    margin: float = 0.0
    heights: list = field(default_factory=list)


def _as_parts(spec) -> list:
    """A specimen as a list of (x, r) parts: one body, or several loaded together."""
    if isinstance(spec, tuple) and len(spec) == 2 and np.ndim(spec[1]) == 1:
        return [spec]
    return list(spec)


def _row(parts: list, axis: int, gap: float) -> tuple:
    """Parts side by side along the first horizontal axis, each centred on the
    loading mid-plane (z = 0) and on the row's other horizontal axes."""
    xs, rs, cursor = [], [], 0.0
    h_axis = 0 if axis != 0 else 1
    for x, r in parts:
        x = np.array(x, float)
        r = np.asarray(r, float)
        lo, hi = (x - r[:, None]).min(0), (x + r[:, None]).max(0)
        shift = -0.5 * (lo + hi)
        shift[h_axis] = cursor - lo[h_axis]
        cursor += hi[h_axis] - lo[h_axis] + gap
        xs.append(x + shift)
        rs.append(r)
    return np.concatenate(xs), np.concatenate(rs)


def arrange(specimens: list, dim: int, axis: int | None = None, spacing: float = 0.5,
            station_tolerance: float | None = 0.15, part_gap: float = 0.1) -> Layout:
    """Lay specimens out for one batch run.

    ``specimens``: one entry per specimen, ``(x, r)`` (element centres, radii, any
    origin) or a list of such parts loaded together (Marsal's three-particle test:
    three stones of about one size, ``part_gap`` x their size apart).  Specimens whose
    heights lie within ``station_tolerance`` of the station's smallest share a
    station (None: every specimen has its own, so each platen's force is its load); neighbours in a row, and stations, are ``spacing`` x the larger height
    apart, so fragments of one never reach another."""
    axis = dim - 1 if axis is None else int(axis)
    if not 0 <= axis < dim:
        raise ValueError(f"arrange: axis {axis} is not an axis of a {dim}D world")
    if not specimens:
        raise ValueError("arrange: no specimens")
    built, heights, nparts = [], [], []
    for k, spec in enumerate(specimens):
        parts = _as_parts(spec)
        for x, r in parts:
            if np.shape(x) != (len(r), dim):
                raise ValueError(f"arrange: specimen {k}: positions {np.shape(x)} do not match "
                                 f"{len(r)} radii in {dim}D")
        size = max(specimen_height(np.asarray(x, float), np.asarray(r, float), axis)
                   for x, r in parts)
        x, r = _row(parts, axis, part_gap * size)
        built.append((x, r))
        heights.append(specimen_height(x, r, axis))
        nparts.append([len(r) for _, r in parts])
    h_axis = 0 if axis != 0 else 1
    order = np.argsort(heights, kind="stable")
    stations, cursor = [], 0.0
    positions = [None] * len(built)
    current = []

    def close_station(members):
        nonlocal cursor
        hmax = max(heights[m] for m in members)
        lo_row, hi_row = np.full(dim, math.inf), np.full(dim, -math.inf)
        for m in members:
            x, r = built[m]
            lo_m = (x - r[:, None]).min(0)
            shift = np.zeros(dim)
            shift[h_axis] = cursor - lo_m[h_axis]
            positions[m] = x + shift
            lo_row = np.minimum(lo_row, (positions[m] - r[:, None]).min(0))
            hi_row = np.maximum(hi_row, (positions[m] + r[:, None]).max(0))
            cursor = hi_row[h_axis] + spacing * heights[m]
        stations.append(Station(list(members), np.delete(lo_row, axis), np.delete(hi_row, axis),
                                hmax))
        cursor += spacing * hmax        # a station's gap: its own spacing plus one more

    for m in order.tolist():
        if current and (station_tolerance is None
                        or heights[m] > (1.0 + station_tolerance) * heights[current[0]]):
            close_station(current)
            current = []
        current.append(m)
    close_station(current)
    allx = np.concatenate([p for p in positions])
    allr = np.concatenate([b[1] for b in built])
    hmax = max(heights)
    margin = 0.5 * hmax
    lo = (allx - allr[:, None]).min(0) - margin
    hi = (allx + allr[:, None]).max(0) + margin
    lo[axis], hi[axis] = -hmax, hmax
    return Layout(positions, [b[1] for b in built], nparts, stations, (lo, hi), axis,
                  margin=0.25 * hmax, heights=heights)


# ---------------------------------------------------------------------- the test
class CrushingTest:
    """Crush specimens (lists of particle ids) of ``world`` between rigid platens.

    ``layout``: the :class:`Layout` the specimens were added from (stations with
    their own finite platens); None: one station, infinite platens (planes / lines)
    around all specimens.  ``speed``: closing speed of each pair of platens [m/s];
    None: ``speed_ratio`` x the wave speed.  ``platen_material``: the platens'
    material (default: the world's first).  ``criterion``: :class:`PeakDrop`.
    ``members``: per specimen, the number of bodies loaded together (Marsal's test:
    3); the load per body is the total / members.  ``sample_every``: steps between
    load samples.  ``max_strain``: a station stops after closing this fraction of its
    height, or ``after_crush`` x its height after its last specimen crushed (to see
    the fragments); ``max_steps``: of the whole run.  ``clearance``: initial platen gap beyond
    the station height, as a fraction of it.  ``thickness`` (2D only): the loads of
    disks are forces per metre of thickness; a number (m) multiplies them by it, and
    ``"size"`` by each specimen's size d, i.e. a stone taken as a slab as thick as it
    is wide, whose load is a force in N as Marsal's (:mod:`tidem.breakage.marsal`)."""

    def __init__(self, world, specimens: list, layout: Layout | None = None,
                 speed: float | None = None, speed_ratio: float = 1e-4, platen_material=0,
                 criterion: PeakDrop | None = None, members=None, sample_every: int = 20,
                 max_strain: float = 0.5, max_steps: int = 2_000_000, clearance: float = 0.002,
                 axis: int | None = None, thickness=None, after_crush: float = 0.0):
        self.world = w = world
        if not specimens:
            raise ValueError("CrushingTest: no specimens")
        self.specimens = [np.asarray(s, np.int64).ravel() for s in specimens]
        for k, ids in enumerate(self.specimens):
            if not len(ids):
                raise ValueError(f"CrushingTest: specimen {k} has no particles")
            w._checked_ids(ids, f"CrushingTest specimen {k}")
        self.layout = layout
        self.axis = (layout.axis if layout is not None else w.dim - 1) if axis is None else int(axis)
        self.criterion = criterion or PeakDrop()
        for name, val, lo in (("sample_every", sample_every, 1), ("max_steps", max_steps, 1)):
            if not (isinstance(val, (int, np.integer)) and val >= lo):
                raise ValueError(f"CrushingTest: {name} must be a whole number >= {lo}, got {val}")
        if not 0.0 < max_strain < 1.0:
            raise ValueError(f"CrushingTest: max_strain must be in (0, 1), got {max_strain}")
        if not speed_ratio > 0:
            raise ValueError(f"CrushingTest: speed_ratio must be > 0, got {speed_ratio}")
        self.sample_every, self.max_steps, self.max_strain = int(sample_every), int(max_steps), max_strain
        self.clearance = float(clearance)
        if not 0.0 <= after_crush < 1.0:
            raise ValueError(f"CrushingTest: after_crush must be in [0, 1), got {after_crush}")
        self.after_crush = float(after_crush)
        self.members = np.ones(len(self.specimens)) if members is None else \
            np.broadcast_to(np.asarray(members, float), (len(self.specimens),)).copy()
        x, r = w.positions, w.radii
        self.heights = np.array([specimen_height(x[s], r[s], self.axis) for s in self.specimens])
        self.sizes = np.array([specimen_size(x[s], r[s]) for s in self.specimens])
        self.thickness = self._thickness(thickness)
        self.owner = np.full(w.n, -1, np.int64)
        for k, ids in enumerate(self.specimens):
            if np.any(self.owner[ids] >= 0):
                raise ValueError(f"CrushingTest: specimen {k} shares particles with another")
            self.owner[ids] = k
        self.wave_speed = self._wave_speed()
        self.speed = float(speed) if speed is not None else speed_ratio * self.wave_speed
        if not self.speed > 0:
            raise ValueError(f"CrushingTest: speed must be > 0, got {speed}")
        self.stations = self._stations()
        self.station_of = np.zeros(len(self.specimens), np.int64)
        for s, st in enumerate(self.stations):
            self.station_of[st.members] = s
        self.platens = [self._add_platens(st, platen_material) for st in self.stations]
        # one specimen per station: the platen's own force is the specimen's load
        self._per_wall = all(len(st.members) == 1 for st in self.stations)
        self.reset()

    def reset(self):
        """Forget the samples and set the platens closing again: after
        ``world.load_state`` of a state saved before :meth:`run`, the same specimens
        (e.g. with other bond strengths) are crushed anew, without a new World."""
        e = np.eye(self.world.dim)[self.axis]
        for b, t in self.platens:
            self.world.set_wall_velocity(b, velocity=0.5 * self.speed * e)
            self.world.set_wall_velocity(t, velocity=-0.5 * self.speed * e)
        self.rows: list = []
        self.peak = np.full(len(self.specimens), -math.inf)
        self.peak_u = np.zeros(len(self.specimens))
        self.peak_step = np.zeros(len(self.specimens), np.int64)
        self.crushed = np.zeros(len(self.specimens), bool)
        self.crush_u = np.zeros(len(self.specimens))
        self.running = np.ones(len(self.stations), bool)
        self.start_step = None

    # ------------------------------------------------------------------ set-up
    def _thickness(self, thickness) -> np.ndarray:
        """The factor that turns each specimen's load into the reported one."""
        n = len(self.specimens)
        if thickness is None:
            return np.ones(n)
        if self.world.dim != 2:
            raise ValueError("CrushingTest: thickness is for 2D (disks) only")
        if isinstance(thickness, str):
            if thickness != "size":
                raise ValueError(f"CrushingTest: thickness must be a length or 'size', got {thickness!r}")
            return self.sizes.copy()
        if not (isinstance(thickness, (int, float)) and thickness > 0):
            raise ValueError(f"CrushingTest: thickness must be > 0, got {thickness!r}")
        return np.full(n, float(thickness))

    def _wave_speed(self) -> float:
        """c = d_e / t_c: one element diameter per critical time (contacts and bonds)."""
        ids = np.concatenate(self.specimens)
        d_e = 2.0 * float(np.median(self.world.radii[ids]))
        return d_e / self.world.critical_timestep()

    def _stations(self) -> list:
        if self.layout is not None:
            if len(self.layout.positions) != len(self.specimens):
                raise ValueError(f"CrushingTest: the layout holds {len(self.layout.positions)} "
                                 f"specimens, {len(self.specimens)} given")
            return self.layout.stations
        x, r = self.world.positions, self.world.radii
        ids = np.concatenate(self.specimens)
        lo = np.delete((x[ids] - r[ids, None]).min(0), self.axis)
        hi = np.delete((x[ids] + r[ids, None]).max(0), self.axis)
        return [Station(list(range(len(self.specimens))), lo, hi, float(self.heights.max()))]

    def _axial_span(self, members) -> tuple:
        x, r = self.world.positions, self.world.radii
        ids = np.concatenate([self.specimens[m] for m in members])
        return float((x[ids, self.axis] - r[ids]).min()), float((x[ids, self.axis] + r[ids]).max())

    def _add_platens(self, st: Station, material) -> tuple:
        """Bottom and top platen of a station, ``clearance`` clear of its specimens."""
        w, a, dim = self.world, self.axis, self.world.dim
        lo_z, hi_z = self._axial_span(st.members)
        gap = self.clearance * st.height
        e = np.eye(dim)[a]
        v = 0.5 * self.speed * e
        if self.layout is None:
            bottom = w.add_plane(e * (lo_z - gap), e, material=material, velocity=v,
                                 name="platen_bottom")
            top = w.add_plane(e * (hi_z + gap), -e, material=material, velocity=-v, name="platen_top")
            return bottom, top
        margin = self.layout.margin
        lo = np.insert(st.lo - margin, a, 0.0)
        hi = np.insert(st.hi + margin, a, 0.0)
        walls = []
        for z, vel, name in ((lo_z - gap, v, "bottom"), (hi_z + gap, -v, "top")):
            corner = lo.copy()
            corner[a] = z
            h = [k for k in range(dim) if k != a]
            edges = [np.eye(dim)[k] * (hi[k] - lo[k]) for k in h]
            label = f"platen_{name}_{len(w.wall_specs) // 2}"
            if dim == 2:
                walls.append(w.add_segment(corner, corner + edges[0], material=material,
                                           velocity=vel, name=label))
            else:
                walls.append(w.add_rect(corner, edges[0], edges[1], material=material,
                                        velocity=vel, name=label))
        return tuple(walls)

    # ------------------------------------------------------------------ sampling
    def gaps(self) -> np.ndarray:
        """Current gap between each station's platens."""
        p = self.world.wall_positions()[:, self.axis]
        return np.array([p[t] - p[b] for b, t in self.platens])

    def loads(self) -> np.ndarray:
        """Each specimen's load now: the mean of its pushes on the bottom and top
        platens along the axis, divided by its ``members``."""
        w, a = self.world, self.axis
        if self._per_wall:
            f = w.wall_forces()[:, a]
            total = np.zeros(len(self.specimens))
            for s, (b, t) in enumerate(self.platens):
                total[self.stations[s].members[0]] = 0.5 * (f[t] - f[b])
            return total * self.thickness / self.members
        cf = w.contact_forces(walls=True)
        pid = cf["wall_particle"].astype(np.int64)
        # particles added since (fragments of a breakage) belong to no specimen
        spec = np.where(pid < len(self.owner), self.owner[np.minimum(pid, len(self.owner) - 1)], -1)
        wall = cf["wall"].astype(np.int64)
        fa = cf["wall_force"][:, a]
        top = np.zeros(len(w.wall_specs), bool)
        top[[t for _, t in self.platens]] = True
        sign = np.where(top[wall], 1.0, -1.0)
        ok = spec >= 0
        total = np.bincount(spec[ok], weights=0.5 * sign[ok] * fa[ok], minlength=len(self.specimens))
        return total * self.thickness / self.members

    def _sample(self, start: bool = False):
        w = self.world
        gap = self.gaps()[self.station_of]
        u = np.maximum(0.0, self.heights - gap)
        # at the start the platens are clear of the specimens (and the wall forces of a
        # restored World are those of the step before the restore)
        f = np.zeros(len(self.specimens)) if start else self.loads()
        self.rows.append((w.step_count, w.time, u, f))
        live = ~self.crushed & self.running[self.station_of]
        up = live & (f > self.peak)
        self.peak[up], self.peak_u[up], self.peak_step[up] = f[up], u[up], w.step_count
        for k in np.flatnonzero(live & ~up):
            if self.criterion.dropped(self.peak[k], f[k], self.peak_u[k] / self.heights[k]):
                self.crushed[k] = True
                self.crush_u[k] = u[k]
        strain = 1.0 - self.gaps() / np.array([st.height for st in self.stations])
        for s, st in enumerate(self.stations):
            done = self.crushed[st.members].all() and np.all(
                u[st.members] >= self.crush_u[st.members] + self.after_crush * self.heights[st.members])
            if self.running[s] and (done or strain[s] >= self.max_strain):
                self._stop(s)

    def _stop(self, s: int):
        self.running[s] = False
        for k in self.platens[s]:
            self.world.set_wall_velocity(k, velocity=np.zeros(self.world.dim))

    # ------------------------------------------------------------------ running
    def run(self, out=None, plot: bool = True, progress=None) -> dict:
        """Close the platens until every station stopped (or ``max_steps``); writes
        the outputs in ``out`` (if given) and returns :meth:`summary`."""
        w = self.world
        self.start_step = w.step_count
        self._sample(start=True)
        while self.running.any() and w.step_count - self.start_step < self.max_steps:
            w.run(steps=self.sample_every)
            self._sample()
            if progress is not None:
                progress(self)
        for s in np.flatnonzero(self.running):
            self._stop(s)
        if out is not None:
            self.write(out, plot=plot)
        return self.summary()

    def history(self) -> dict:
        """Per specimen, the sampled ``displacement`` and ``force`` (arrays of shape
        (samples, specimens)), and ``step``, ``time``."""
        if not self.rows:
            return {"step": np.zeros(0, int), "time": np.zeros(0),
                    "displacement": np.zeros((0, len(self.specimens))),
                    "force": np.zeros((0, len(self.specimens)))}
        step, t, u, f = zip(*self.rows)
        return {"step": np.array(step), "time": np.array(t), "displacement": np.array(u),
                "force": np.array(f)}

    def results(self) -> dict:
        """Per specimen: ``size`` (circumscribed diameter), ``height``, ``station``,
        ``crushing_load`` (the peak before the first major drop; the largest load
        where none came), ``displacement`` at it, ``crushed``, ``members``."""
        h = self.history()
        load, disp = np.zeros(len(self.specimens)), np.zeros(len(self.specimens))
        for k in range(len(self.specimens)):
            res = crushing_load(h["displacement"][:, k], h["force"][:, k], self.criterion,
                                self.heights[k]) \
                if len(h["step"]) else {"load": 0.0, "displacement": 0.0}
            load[k], disp[k] = res["load"], res["displacement"]
        return {"size": self.sizes, "height": self.heights, "station": self.station_of,
                "crushing_load": load, "displacement": disp, "crushed": self.crushed.copy(),
                "members": self.members}

    def summary(self) -> dict:
        res = self.results()
        w = self.world
        return {"specimens": len(self.specimens), "stations": len(self.stations),
                "crushed": int(res["crushed"].sum()), "speed": self.speed,
                "wave_speed": self.wave_speed, "speed_ratio": self.speed / self.wave_speed,
                "dt": w.dt, "steps": w.step_count - (self.start_step or 0),
                "criterion": {"drop": self.criterion.drop, "min_load": self.criterion.min_load,
                              "min_strain": self.criterion.min_strain},
                "crushing_load_mean": float(np.mean(res["crushing_load"])),
                "crushing_load_std": float(np.std(res["crushing_load"])),
                "results": {k: np.asarray(v).tolist() for k, v in res.items()}}

    # ------------------------------------------------------------------ output
    def write(self, out, plot: bool = True, curves: int = 12):
        """history.csv, results.csv, summary.json and (``plot``) force_displacement.png
        in ``out``."""
        from .. import io as tio

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        h = self.history()
        buf = _io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["step", "time", "specimen", "station", "displacement", "force"])
        for row in range(len(h["step"])):
            for k in range(len(self.specimens)):
                wr.writerow([int(h["step"][row]), repr(float(h["time"][row])), k,
                             int(self.station_of[k]), repr(float(h["displacement"][row, k])),
                             repr(float(h["force"][row, k]))])
        tio.atomic_write_text(out / "history.csv", buf.getvalue())
        res = self.results()
        buf = _io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        keys = list(res)
        wr.writerow(["specimen"] + keys)
        for k in range(len(self.specimens)):
            wr.writerow([k] + [repr(float(res[key][k])) if res[key].dtype.kind == "f"
                               else int(res[key][k]) for key in keys])
        tio.atomic_write_text(out / "results.csv", buf.getvalue())
        tio.atomic_write_text(out / "summary.json", json.dumps(self.summary(), indent=2) + "\n")
        if plot:
            self.plot(out / "force_displacement.png", curves)

    def plot(self, path, curves: int = 12):
        """Load against platen displacement of up to ``curves`` specimens, with every
        specimen's crushing point (skipped without matplotlib)."""
        from .. import io as tio

        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return
        h, res = self.history(), self.results()
        show = np.linspace(0, len(self.specimens) - 1, min(curves, len(self.specimens))).astype(int)
        data = {f"#{k} d = {self.sizes[k]:.3g} m": (h["displacement"][:, k], h["force"][:, k])
                for k in np.unique(show)}
        tio.plot_force_displacement(path, data,
                                    peaks=(res["displacement"], res["crushing_load"]),
                                    title=f"crushing: {len(self.specimens)} specimens")


# ---------------------------------------------------------------------- the lab case
def _case_batch(case: dict, arch):
    """The clusters, bond law and crushing batch of a crushing case."""
    from ..breakage import clusters as C
    from ..breakage import marsal
    from .cases import _material_kwargs

    t, dim = case["test"], case["dim"]
    rng = np.random.default_rng(case["seed"])
    cl = t["cluster"]
    templates = C.templates_from_spec(cl, dim, rng)
    law = C.bond_law_from_spec(t["bond"], cl)
    material = {"name": t["material"], **_material_kwargs(case, t["material"])}
    platen = None if t["platen_material"] is None else \
        {"name": t["platen_material"], **_material_kwargs(case, t["platen_material"])}
    thickness = ("size" if t["thickness"] == "size" else None) if dim == 2 else None
    criterion = PeakDrop(t["drop"], t["min_load"], t["min_strain"])
    batch = marsal.crushing_batch(
        templates, t["sizes"], law, material, dim=dim, per_size=t["per_size"], rotate=cl["rotate"],
        rng=rng, speed_ratio=t["speed_ratio"], criterion=criterion, thickness=thickness,
        arch=arch or case["arch"], local_damping=case["engine"]["local_damping"],
        dt_safety=case["engine"]["dt_safety"], platen_material=platen,
        sample_every=t["sample_every"], max_strain=t["max_strain"], three_stones=t["three_stones"],
        after_crush=t["after_crush"])
    return batch, law, material, thickness, templates


def _fragment_snapshot(path, batch):
    """The clusters after crushing, each fragment in its own colour."""
    from .. import io as tio
    from ..breakage import clusters as C

    w = batch.world
    labels = C.fragments(w, batch.clusters).astype(float)
    order = np.random.default_rng(0).permutation(int(labels.max()) + 1)   # neighbours apart
    values = np.where(labels >= 0, order[labels.astype(int).clip(0)], -1.0)
    lo, hi = batch.layout.domain
    title = "fragments after crushing (one colour each)"
    if w.dim == 2:
        tio.snapshot_2d(path, w.positions, w.radii, values, lo, hi, cmap="viridis",
                        label="fragment", title=title)
    else:
        tio.snapshot_3d(path, w.positions, w.radii, values, lo, hi, view="xz", cmap="viridis",
                        label="fragment", title=title)


def run_crushing_case(case: dict, out_dir, arch: str | None = None, log=None) -> dict:
    """Run a resolved crushing case (``test.type: crushing``) and write, in ``out_dir``:
    ``case.resolved.yaml``; ``crushing/`` (the last round's ``history.csv``,
    ``results.csv``, ``summary.json``); ``force_displacement.png``, ``marsal.png``
    (loads against size with the fit and the target), ``fragments.png``; with
    ``test.marsal``, ``calibrated_material.yaml``; and ``summary.json``."""
    import time as _time

    from .. import __version__
    from .. import io as tio
    from ..breakage import marsal
    from .cases import _has_matplotlib, write_resolved, write_summary

    log = log or (lambda message: None)
    t_start = _time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("force_displacement.png", "marsal.png", "fragments.png", "calibrated_material.yaml"):
        (out / name).unlink(missing_ok=True)
    write_resolved(out, case)
    t, m = case["test"], case["test"]["marsal"]
    batch, law, material, thickness, _ = _case_batch(case, arch)
    w = batch.world
    try:
        calibration = None
        if m["eta"] is not None:
            target = marsal.MarsalLaw(m["eta"], m["exponent"])
            log(f"{case['name']}: Marsal calibration on P = {target.eta:.4g} d^{target.exponent:g}")
            calibration = marsal.calibrate(target, None, t["sizes"], law, material, dim=case["dim"],
                                           thickness=thickness, tol_exponent=m["tol_exponent"],
                                           tol_eta=m["tol_eta"], max_rounds=m["max_rounds"],
                                           batch=batch, log=log)
            law = calibration["law"]
            marsal.write_material(out / "calibrated_material.yaml", calibration, material)
        log(f"{case['name']}: crushing {len(batch.test.specimens)} specimens")
        res = marsal.crush_clusters(batch, law, out=out / "crushing", plot=False)
        sizes, loads, crushed = res["sizes"], res["loads"], res["crushed"]
        fit = marsal.fit_marsal(sizes[loads > 0], loads[loads > 0]) \
            if len(np.unique(sizes[loads > 0])) > 1 else None
        rows = []
        for d in np.unique(sizes):
            on = sizes == d
            rows.append({"run": f"d_{1e3 * d:g}mm", "size": float(d), "specimens": int(on.sum()),
                         "crushing_load": float(np.mean(loads[on])), "loads": loads[on].tolist(),
                         "crushed": int(crushed[on].sum()),
                         "B_g": float(np.mean(res["breakage"]["broken"][
                             np.repeat(on, int(batch.test.members.max()))]))})
        plots = []
        if case["output"]["plots"] and _has_matplotlib():
            batch.test.plot(out / "force_displacement.png")
            plots.append("force_displacement.png")
            laws = {}
            if fit is not None:
                laws["fit"] = (fit.eta, fit.exponent)
            if calibration is not None:
                laws["target"] = (calibration["target"].eta, calibration["target"].exponent)
            tio.plot_marsal(out / "marsal.png", sizes, np.maximum(loads, 1e-300), laws,
                            crushed=crushed, title=f"{case['name']}: crushing load against size")
            plots.append("marsal.png")
        _fragment_snapshot(out / "fragments.png", batch)
        total = _time.perf_counter() - t_start
        summary = {"case": case["name"], "test": "crushing", "dim": case["dim"], "n_particles": w.n,
                   "dt": w.dt, "steps": int(w.step_count), "rounds": batch.rounds,
                   "specimens": len(batch.test.specimens), "results": rows,
                   "fit": None if fit is None else fit.as_dict(),
                   "bond": law.as_dict(), "thickness": thickness,
                   "marsal": None if calibration is None else {
                       "target": calibration["target"].as_dict(), "fit": calibration["fit"].as_dict(),
                       "converged": calibration["converged"], "rounds": calibration["rounds"]},
                   "crushing": res["summary"], "plots": plots,
                   "wall_seconds": round(total, 3), "timings": {"total_s": round(total, 3)},
                   "arch": w.arch, "tidem_version": __version__}
        return write_summary(out, summary)
    finally:
        batch.destroy()
