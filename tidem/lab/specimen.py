"""The specimen of a lab test: the walls that bound it and its current shape.

A specimen owns the walls of a World that enclose the sample and reads its
current dimensions from their positions: lengths, volume and the area of each
wall (seed 001 eq. 5 divides a wall's force by it).  Two shapes:

* :class:`BoxSpecimen`: an axis-aligned box of ``2 dim`` planes (lines in 2D),
  normals inwards; walls ``xmin, xmax, ymin, ymax(, zmin, zmax)``.  In 2D a
  wall's "area" is its length (disks have unit thickness) and the volume is an area.
* :class:`CylinderSpecimen` (3D): the inner surface of a cylinder (``lateral``)
  between two platens (``bottom``, ``top``), axis z.

The axial direction (platens) is the last axis unless ``axial_axis`` says otherwise.
"""

from __future__ import annotations

import math

import numpy as np

AXES = "xyz"


class BoxSpecimen:
    kind = "box"

    def __init__(self, world, lo, hi, material=0, axial_axis: int | None = None):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        self.world, self.dim = world, world.dim
        if lo.shape != (self.dim,) or hi.shape != (self.dim,):
            raise ValueError(f"specimen box: lo and hi need {self.dim} coordinates")
        if np.any(hi <= lo):
            raise ValueError(f"specimen box: hi {hi} must exceed lo {lo} on every axis")
        self.axial_axis = self.dim - 1 if axial_axis is None else int(axial_axis)
        if not 0 <= self.axial_axis < self.dim:
            raise ValueError(f"specimen box: axial_axis {axial_axis} is not an axis of {self.dim}D")
        self.walls: dict[str, int] = {}
        self._axis: dict[int, int] = {}
        for a in range(self.dim):
            for side, point, sign in (("min", lo, 1.0), ("max", hi, -1.0)):
                normal = np.zeros(self.dim)
                normal[a] = sign
                name = f"{AXES[a]}{side}"
                k = world.add_plane(point.copy(), normal, material=material, name=name)
                self.walls[name] = k
                self._axis[k] = a
        self.lengths0 = hi - lo
        self.volume0 = float(np.prod(self.lengths0))

    # ------------------------------------------------------------------ roles
    @property
    def axial_walls(self) -> tuple[int, int]:
        """(bottom, top) platens: the min and max walls of the axial axis."""
        a = AXES[self.axial_axis]
        return self.walls[f"{a}min"], self.walls[f"{a}max"]

    @property
    def lateral_walls(self) -> list[int]:
        return [k for k, a in self._axis.items() if a != self.axial_axis]

    def axis_of(self, wall: int) -> int:
        return self._axis[wall]

    def direction(self, wall: int) -> np.ndarray:
        """Inward unit normal of a wall."""
        return np.asarray(self.world.wall_specs[wall]["normal"], float)

    # ------------------------------------------------------------------ shape now
    def bounds(self, positions=None) -> tuple[np.ndarray, np.ndarray]:
        p = self.world.wall_positions() if positions is None else positions
        lo = np.array([p[self.walls[f"{AXES[a]}min"], a] for a in range(self.dim)])
        hi = np.array([p[self.walls[f"{AXES[a]}max"], a] for a in range(self.dim)])
        return lo, hi

    def lengths(self, positions=None) -> np.ndarray:
        lo, hi = self.bounds(positions)
        return hi - lo

    def axial_length(self, lengths=None) -> float:
        L = self.lengths() if lengths is None else lengths
        return float(L[self.axial_axis])

    def lateral_lengths(self, lengths=None) -> np.ndarray:
        L = self.lengths() if lengths is None else lengths
        return np.delete(L, self.axial_axis)

    def volume(self, lengths=None) -> float:
        return float(np.prod(self.lengths() if lengths is None else lengths))

    def areas(self, lengths=None) -> np.ndarray:
        """Area of every specimen wall, indexed by wall id: the product of the
        other axes' current lengths (a length in 2D)."""
        L = self.lengths() if lengths is None else lengths
        out = np.zeros(len(self.world.wall_specs))
        for k, a in self._axis.items():
            out[k] = float(np.prod(np.delete(L, a)))
        return out

    def centre(self) -> np.ndarray:
        lo, hi = self.bounds()
        return 0.5 * (lo + hi)

    def inside(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds()
        return np.all((x >= lo) & (x <= hi), axis=1)

    def outline(self, view_axes=(0, 1)) -> list[np.ndarray]:
        """Closed polyline of the box seen along the other axis (for snapshots)."""
        lo, hi = self.bounds()
        h, v = view_axes
        return [np.array([[lo[h], lo[v]], [hi[h], lo[v]], [hi[h], hi[v]], [lo[h], hi[v]],
                          [lo[h], lo[v]]])]

    def place(self, lo, hi):
        """Move the walls to the box ``lo``..``hi`` (contraction during preparation)."""
        for a in range(self.dim):
            for side, bound in (("min", lo), ("max", hi)):
                k = self.walls[f"{AXES[a]}{side}"]
                point = np.array(self.world.wall_positions()[k])
                point[a] = bound[a]
                self.world.move_wall(k, point=point)


class CylinderSpecimen:
    kind = "cylinder"
    axial_axis = 2

    def __init__(self, world, base_center, radius: float, height: float, material=0):
        if world.dim != 3:
            raise ValueError("a cylindrical specimen needs a 3D world")
        if not (radius > 0 and height > 0):
            raise ValueError(f"cylinder specimen: radius and height must be > 0, got {radius}, {height}")
        self.world, self.dim = world, 3
        c = np.asarray(base_center, float).reshape(3)
        self.axis_point = c.copy()
        lateral = world.add_cylinder(c + np.array([0.0, 0.0, 0.5 * height]), radius, axis=(0, 0, 1),
                                     material=material, name="lateral")
        bottom = world.add_plane(c, (0, 0, 1), material=material, name="bottom")
        top = world.add_plane(c + np.array([0.0, 0.0, height]), (0, 0, -1), material=material,
                              name="top")
        self.walls = {"lateral": lateral, "bottom": bottom, "top": top}
        self.lengths0 = np.array([radius, height])
        self.volume0 = math.pi * radius**2 * height

    @property
    def axial_walls(self) -> tuple[int, int]:
        return self.walls["bottom"], self.walls["top"]

    @property
    def lateral_walls(self) -> list[int]:
        return [self.walls["lateral"]]

    def axis_of(self, wall: int) -> int | None:
        return 2 if wall in self.axial_walls else None

    def direction(self, wall: int) -> np.ndarray:
        if wall == self.walls["lateral"]:
            raise ValueError("the lateral wall of a cylinder moves radially, not along a normal")
        return np.asarray(self.world.wall_specs[wall]["normal"], float)

    def radius(self) -> float:
        return float(self.world.wall_radii()[self.walls["lateral"]])

    def height(self, positions=None) -> float:
        p = self.world.wall_positions() if positions is None else positions
        return float(p[self.walls["top"], 2] - p[self.walls["bottom"], 2])

    def lengths(self, positions=None) -> np.ndarray:
        """(R, H): radius and height."""
        return np.array([self.radius(), self.height(positions)])

    def axial_length(self, lengths=None) -> float:
        return float((self.lengths() if lengths is None else lengths)[1])

    def lateral_lengths(self, lengths=None) -> np.ndarray:
        """Diameter (the lateral size, for strains eq. 8 use the radius)."""
        return np.array([2.0 * (self.lengths() if lengths is None else lengths)[0]])

    def volume(self, lengths=None) -> float:
        R, H = self.lengths() if lengths is None else lengths
        return math.pi * R * R * H

    def areas(self, lengths=None) -> np.ndarray:
        """Lateral 2 pi R H, platens pi R^2, indexed by wall id."""
        R, H = self.lengths() if lengths is None else lengths
        out = np.zeros(len(self.world.wall_specs))
        out[self.walls["lateral"]] = 2.0 * math.pi * R * H
        out[self.walls["bottom"]] = out[self.walls["top"]] = math.pi * R * R
        return out

    def centre(self) -> np.ndarray:
        p = self.world.wall_positions()
        z = 0.5 * (p[self.walls["bottom"], 2] + p[self.walls["top"], 2])
        return np.array([self.axis_point[0], self.axis_point[1], z])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        R, H = self.lengths()
        p = self.world.wall_positions()
        lo = np.array([self.axis_point[0] - R, self.axis_point[1] - R, p[self.walls["bottom"], 2]])
        return lo, lo + np.array([2 * R, 2 * R, H])

    def inside(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds()
        rho = np.hypot(x[:, 0] - self.axis_point[0], x[:, 1] - self.axis_point[1])
        return (rho <= self.radius()) & (x[:, 2] >= lo[2]) & (x[:, 2] <= hi[2])

    def outline(self, view_axes=(0, 2)) -> list[np.ndarray]:
        """The cylinder seen from the side (x or y horizontal, z up)."""
        lo, hi = self.bounds()
        h = view_axes[0]
        return [np.array([[lo[h], lo[2]], [hi[h], lo[2]], [hi[h], hi[2]], [lo[h], hi[2]],
                          [lo[h], lo[2]]])]

    def place(self, radius: float, bottom: float, top: float):
        """Move the lateral wall and the platens (contraction during preparation)."""
        self.world.move_wall(self.walls["lateral"], radius=radius)
        for name, z in (("bottom", bottom), ("top", top)):
            k = self.walls[name]
            point = np.array(self.world.wall_positions()[k])
            point[2] = z
            self.world.move_wall(k, point=point)
