"""Periodic cell: the space a periodic world lives in, and how it deforms.

The cell is spanned by the columns of ``H`` from the fixed corner ``lo``
(YADE's ``Cell.hSize``; PFC's periodic domain); a point's reduced coordinates
are ``s = H^-1 (x - lo)``, in [0, 1) on a periodic axis.  A non-periodic axis
keeps its domain extent in ``H`` (for the volume) and never deforms.

The neighbour list stores, per pair, the integer image ``k`` (each component
-1, 0 or 1) of the partner: its image sits at ``x_j + H k`` and moves at
``v_j + dH/dt k``.  Stored at the build, it stays right while the cell deforms
and while a particle drifts out of the cell until the next build wraps it back
(to ``x - H k``, at the velocity ``v - dH/dt k`` of that image).

Deformation: the cell velocity ``dH/dt`` is held constant between two settings
of the velocity gradient ``L`` (``dH/dt = L H`` at the setting), and each setting
adds the change of the affine field ``L (x - lo)`` to the particle velocities
(YADE's homothetic velocity resize, ``Cell.homoDeform``).  With a constant cell
velocity, a particle on the affine field keeps its reduced coordinates exactly in
the centred-difference scheme (``x += v dt`` and ``H += dH/dt dt`` are the same
linear map), so a homogeneous deformation stays homogeneous to round-off without
YADE's second-order velocity correction; between settings the cell size grows
linearly (``1 + rate t``).  A servo that resets the rate often gives the true
(logarithmic) strain rate piecewise.
"""

import itertools
import math

import numpy as np
import taichi as ti

AXES = "xyz"


def image_code(k) -> int:
    """One int per image vector (components in {-1, 0, 1}): sum (k_d + 1) 3^d."""
    return int(sum((int(kd) + 1) * 3 ** d for d, kd in enumerate(k)))


def no_image(dim: int) -> int:
    """The code of the zero image (the partner itself)."""
    return (3 ** dim - 1) // 2


def image_vectors_np(code: np.ndarray, dim: int) -> np.ndarray:
    """numpy decoding of image codes into integer vectors, shape (..., dim)."""
    code = np.asarray(code, np.int64)
    return np.stack([(code // 3 ** d) % 3 - 1 for d in range(dim)], axis=-1)


def cell_widths(h: np.ndarray) -> np.ndarray:
    """Distance between opposite faces of the cell along each reduced axis:
    1 / |row d of H^-1| (the face spacing of a sheared cell shrinks)."""
    return 1.0 / np.linalg.norm(np.linalg.inv(h), axis=1)


MIN_PERIODIC_CELLS = 3


def periodic_grid_cells(width: float, cell: float) -> int:
    """Grid cells along a periodic axis: as many as fit.  At least
    MIN_PERIODIC_CELLS are needed, so that the -1, 0, +1 neighbour cells are
    distinct and a pair is seen through one image only."""
    return int(math.floor(width / cell * (1.0 + 1e-12)))


def wrap_np(x: np.ndarray, lo: np.ndarray, h: np.ndarray, periodic) -> np.ndarray:
    """Positions moved into the cell on the periodic axes (numpy)."""
    per = np.asarray(periodic, bool)
    s = (x - lo) @ np.linalg.inv(h).T
    k = np.where(per, np.floor(s), 0.0)
    return x - k @ h.T


def periodic_pairs_np(x: np.ndarray, lo: np.ndarray, h: np.ndarray, periodic, reach: float):
    """Pairs i < j closer than ``reach`` through the nearest image (numpy/scipy).

    Returns ``i``, ``j``, the branch vectors ``x_j + H k - x_i`` from the wrapped
    positions, and the images ``k``.  Images are built for the particles within
    ``reach`` of a face only; the cell must be wider than 2 ``reach`` (which the
    neighbour grid guarantees) so that one image at most is within reach."""
    from scipy.spatial import cKDTree

    dim = x.shape[1]
    per = np.asarray(periodic, bool)
    xw = wrap_np(x, lo, h, per)
    s = (xw - lo) @ np.linalg.inv(h).T
    margin = reach / cell_widths(h)
    pts, idx, img = [xw], [np.arange(len(x))], [np.zeros((len(x), dim), int)]
    for k in itertools.product((-1, 0, 1), repeat=dim):
        k = np.asarray(k)
        if not k.any() or np.any(k[~per] != 0):
            continue
        # the image x + H k is near the cell when x is near the face opposite to k
        near = np.ones(len(x), bool)
        for d in np.flatnonzero(k):
            near &= (s[:, d] > 1.0 - margin[d]) if k[d] < 0 else (s[:, d] < margin[d])
        sel = np.flatnonzero(near)
        pts.append(xw[sel] + k @ h.T)
        idx.append(sel)
        img.append(np.broadcast_to(k, (len(sel), dim)))
    ext = np.concatenate(pts)
    owner = np.concatenate(idx)
    kimg = np.concatenate(img)
    if len(x) < 2:
        z = np.zeros(0, int)
        return z, z, np.zeros((0, dim)), np.zeros((0, dim), int)
    m = cKDTree(xw).sparse_distance_matrix(cKDTree(ext), reach, output_type="ndarray")
    a, b = m["i"].astype(np.int64), m["j"].astype(np.int64)
    j = owner[b]
    keep = j > a                   # each pair once; a particle's own images dropped
    a, b, j = a[keep], b[keep], j[keep]
    order = np.lexsort((j, a))
    a, b, j = a[order], b[order], j[order]
    return a, j, ext[b] - xw[a], kimg[b]


@ti.data_oriented
class Cell:
    """Cell matrix, its velocity and the affine velocity gradient (fields, so a
    change never recompiles)."""

    def __init__(self, dim: int, dtype, lo, size, periodic):
        self.dim, self.dtype = dim, dtype
        self.lo = tuple(float(v) for v in lo)
        self.periodic = tuple(bool(p) for p in periodic)
        fb = ti.FieldsBuilder()
        mat = lambda: ti.Matrix.field(dim, dim, dtype)  # noqa: E731
        self.h, self.hinv, self.hdot, self.laff, self.dl = (mat() for _ in range(5))
        fb.place(self.h, self.hinv, self.hdot, self.laff, self.dl)
        self._tree = fb.finalize()
        h0 = np.diag(np.asarray(size, float))
        self.h.from_numpy(h0)
        self.hinv.from_numpy(np.linalg.inv(h0))
        zero = np.zeros((dim, dim))
        for f in (self.hdot, self.laff, self.dl):
            f.from_numpy(zero)

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    # ------------------------------------------------------------------ kernels
    @ti.func
    def image(self, code):
        """Shift ``H k`` and velocity shift ``dH/dt k`` of the partner image ``code``."""
        k = ti.Vector.zero(self.dtype, self.dim)
        c = code
        for d in ti.static(range(self.dim)):
            k[d] = c % 3 - 1
            c //= 3
        return self.h[None] @ k, self.hdot[None] @ k

    @ti.func
    def affine_velocity(self, x):
        return self.laff[None] @ (x - ti.Vector(self.lo, dt=self.dtype))

    @ti.func
    def outside(self, x):
        """The whole cell vectors ``k`` (periodic axes) by which ``x`` lies outside
        the cell: ``x - H k`` is inside (k = 0 when already inside, so a rebuild
        does not perturb it)."""
        s = self.hinv[None] @ (x - ti.Vector(self.lo, dt=self.dtype))
        k = ti.Vector.zero(self.dtype, self.dim)
        for d in ti.static(range(self.dim)):
            if ti.static(self.periodic[d]):
                k[d] = ti.floor(s[d])
        return k

    @ti.func
    def advance(self, dt):
        """One step of cell motion at constant cell velocity (serial)."""
        h = self.h[None] + dt * self.hdot[None]
        self.h[None] = h
        hinv = h.inverse()
        self.hinv[None] = hinv
        self.laff[None] = self.hdot[None] @ hinv

    # ------------------------------------------------------------------ host side
    def matrix(self) -> np.ndarray:
        return self.h.to_numpy()

    def velocity(self) -> np.ndarray:
        return self.hdot.to_numpy()

    def set_velocity_gradient(self, lg: np.ndarray) -> np.ndarray:
        """Set dH/dt = L H; returns the change of the affine velocity gradient,
        which the particles must receive."""
        h = self.h.to_numpy()
        dl = lg - self.laff.to_numpy()
        self.hdot.from_numpy(lg @ h)
        self.laff.from_numpy(lg)
        self.dl.from_numpy(dl)
        return dl

    def load(self, h: np.ndarray, hdot: np.ndarray):
        self.h.from_numpy(h)
        self.hinv.from_numpy(np.linalg.inv(h))
        self.hdot.from_numpy(hdot)
        self.laff.from_numpy(hdot @ np.linalg.inv(h))

    def speed(self) -> float:
        """Upper bound of |dH/dt k| over images k in {-1, 0, 1}^dim: how fast an image
        pair can close in on top of the particles' own motion."""
        return float(np.abs(self.hdot.to_numpy()).sum())

    def check_gradient(self, lg: np.ndarray, where: str):
        for d in range(self.dim):
            for e in range(self.dim):
                if lg[d, e] != 0.0 and not (self.periodic[d] and self.periodic[e]):
                    raise ValueError(f"{where}: velocity gradient entry ({AXES[d]}, {AXES[e]}) "
                                     f"= {lg[d, e]} couples a non-periodic axis; only periodic "
                                     "axes of the cell deform")
