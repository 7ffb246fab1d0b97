"""Neighbour search: uniform cell grid with counting sort, half Verlet list with skin.

Cells are x-major (``c = (ix * ny + iy) * nz + iz``), so after the counting sort the
particles of one x-slab of cells are contiguous in ``order``.  A pair (i, j) is
listed once, by its *owner*: the particle in the lower slab, or the lower index in
the same slab.  Every listed partner of a particle in slab s therefore lies in
slab s or s + 1, which lets the force loop process even slabs, then odd slabs, in
parallel with plain (non-atomic) stores to both partners (see World).

Contact history (the law's ``hist_size`` components per slot) lives in
fixed-capacity slots beside the partner id and is carried over at each rebuild by
looking the pair up in the previous list, under either owner (double buffer).
Capacity overflow is detected and the list regrown by the World (JAX-MD style).

Periodic axes (see cell.py): the grid covers the cell in reduced coordinates, its
cell counts per axis are runtime values (the cell deforms without a new list, hence
without new kernels), a stencil cell past a face wraps to the other side, and each
listed pair keeps the image of its partner (``img``).  The x slabs then form a
ring, whose last slab writes into slab 0: with an odd number of slabs the World
runs that slab on its own after the two colours.
"""

import itertools
import math

import numpy as np
import taichi as ti

from .cell import MIN_PERIODIC_CELLS, no_image, periodic_grid_cells
from .state import INACTIVE
from .walls import wall_contact


def half_stencil(dim: int) -> list[tuple]:
    """Cell offsets scanned by an owner: its own slab (j > i) and the next slab."""
    rng = (-1, 0, 1)
    return [(dx,) + rest for dx in (0, 1) for rest in itertools.product(rng, repeat=dim - 1)]


@ti.data_oriented
class NeighborList:
    def __init__(self, dim: int, capacity: int, slots: int, hist_size: int, dtype,
                 lo, hi, cell: float, skin: float, periodic=None):
        """``hi - lo`` is the extent on a non-periodic axis; on a periodic axis pass
        the cell's face spacing as ``hi - lo`` (the grid is sized for it, and may
        later use fewer cells as the cell shrinks)."""
        self.dim, self.capacity, self.slots, self.hist_size = dim, capacity, slots, hist_size
        self.dtype = dtype
        self.lo = np.asarray(lo, float)
        self.lo_tuple = tuple(float(v) for v in self.lo)
        self.cell = float(cell)
        self.skin = float(skin)
        self.periodic = tuple(bool(p) for p in (periodic if periodic is not None
                                                 else (False,) * dim))
        self.any_periodic = any(self.periodic)
        span = np.asarray(hi, float) - self.lo
        self.dims = tuple(self._periodic_cells(d, span[d]) if self.periodic[d]
                          else max(1, int(math.ceil(span[d] / self.cell))) for d in range(dim))
        self.ncell = int(np.prod(self.dims))
        self.zero_image = no_image(dim)
        self.nslab = self.dims[0]
        self.stencil = half_stencil(dim)
        fb = ti.FieldsBuilder()
        self.cell_count, self.cell_start = ti.field(ti.i32), ti.field(ti.i32)
        fb.dense(ti.i, self.ncell + 2).place(self.cell_count, self.cell_start)
        self.slab_start = ti.field(ti.i32)
        fb.dense(ti.i, self.nslab + 1).place(self.slab_start)
        self.cid, self.order = ti.field(ti.i32), ti.field(ti.i32)
        fb.dense(ti.i, capacity).place(self.cid, self.order)
        self.cnt = ti.field(ti.i32)
        fb.dense(ti.ij, (2, capacity)).place(self.cnt)
        self.nbr = ti.field(ti.i32)
        self.hist = ti.Vector.field(hist_size, dtype)
        if self.any_periodic:
            self.img = ti.field(ti.i32)      # image code of the partner (cell.image_code)
            fb.dense(ti.ijk, (2, capacity, slots)).place(self.nbr, self.hist, self.img)
            # the grid now: cells per axis, and the cell matrix and its inverse
            self.gdim = ti.Vector.field(dim, ti.i32)
            self.h, self.hinv = ti.Matrix.field(dim, dim, dtype), ti.Matrix.field(dim, dim, dtype)
            fb.place(self.gdim, self.h, self.hinv)
        else:
            self.img = None
            fb.dense(ti.ijk, (2, capacity, slots)).place(self.nbr, self.hist)
        self.cur = ti.field(ti.i32)          # which buffer holds the live list
        self.max_count = ti.field(ti.i32)    # largest per-particle count at the last build
        self.n_sorted = ti.field(ti.i32)
        fb.place(self.cur, self.max_count, self.n_sorted)
        self._tree = fb.finalize()
        self.builds = 0
        if self.any_periodic:
            self.gdim[None] = self.dims

    def _periodic_cells(self, d: int, width: float) -> int:
        n = periodic_grid_cells(width, self.cell)
        if n < MIN_PERIODIC_CELLS:
            raise ValueError(f"periodic axis {'xyz'[d]}: the cell ({width:.4g} wide) holds "
                             f"{n} neighbour cells of 2 r_max + skin = {self.cell:.4g}; it needs "
                             f"at least {MIN_PERIODIC_CELLS} (a larger cell or a smaller skin)")
        return n

    def set_cell(self, h: np.ndarray, widths: np.ndarray) -> str | None:
        """Fit the grid to the cell ``h`` before a build (as many cells per periodic
        axis as fit, up to the allocated number).  Returns why it cannot, or None."""
        g = list(self.dims)
        for d in range(self.dim):
            if self.periodic[d]:
                n = periodic_grid_cells(widths[d], self.cell)
                if n < MIN_PERIODIC_CELLS:
                    return (f"periodic axis {'xyz'[d]}: the cell shrank to {widths[d]:.4g}, "
                            f"{n} neighbour cells of 2 r_max + skin = {self.cell:.4g}; at least "
                            f"{MIN_PERIODIC_CELLS} are needed (a larger cell or a smaller skin)")
                g[d] = min(n, self.dims[d])
        self.gdim[None] = g
        self.h[None] = h
        self.hinv[None] = np.linalg.inv(h)
        return None

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    # ------------------------------------------------------------------ kernels
    @ti.func
    def grid(self):
        """Cells per axis now: compile-time constants unless some axis is periodic."""
        g = ti.Vector(self.dims)
        if ti.static(self.any_periodic):
            g = self.gdim[None]
        return g

    @ti.func
    def n_cells(self):
        n = self.ncell
        if ti.static(self.any_periodic):
            g = self.gdim[None]
            n = g[0]
            for d in ti.static(range(1, self.dim)):
                n *= g[d]
        return n

    @ti.func
    def n_slabs(self):
        n = self.nslab
        if ti.static(self.any_periodic):
            n = self.gdim[None][0]
        return n

    @ti.func
    def stencil_offset(self, o):
        """``self.stencil[o]`` at run time: x offset 0 or 1, then the other axes'
        -1, 0, 1 as base-3 digits, the last the fastest (itertools.product's order)."""
        off = ti.Vector([0] * self.dim)
        rest = 3 ** (self.dim - 1)
        off[0] = o // rest
        k = o % rest
        for d in ti.static(range(self.dim - 1, 0, -1)):
            off[d] = k % 3 - 1
            k //= 3
        return off

    @ti.func
    def cell_coords(self, x):
        c = ti.Vector([0] * self.dim)
        g = self.grid()
        s = x
        if ti.static(self.any_periodic):   # reduced coordinates, in [0, 1) when wrapped
            s = self.hinv[None] @ (x - ti.Vector(self.lo_tuple, dt=self.dtype))
        for d in ti.static(range(self.dim)):
            k = 0
            if ti.static(self.periodic[d]):
                k = int(ti.floor(s[d] * g[d]))
            else:
                k = int(ti.floor((x[d] - self.lo[d]) / self.cell))
            c[d] = ti.max(0, ti.min(g[d] - 1, k))
        return c

    @ti.func
    def linear_index(self, c):
        g = self.grid()
        idx = c[0]
        for d in ti.static(range(1, self.dim)):
            idx = idx * g[d] + c[d]
        return idx

    @ti.func
    def lookup_history(self, law: ti.template(), ob, i, j):
        h = ti.Vector.zero(self.dtype, self.hist_size)
        found = False
        for s in range(ti.min(self.cnt[ob, i], self.slots)):
            if self.nbr[ob, i, s] == j:
                h = self.hist[ob, i, s]
                found = True
                break
        if not found:
            for s in range(ti.min(self.cnt[ob, j], self.slots)):
                if self.nbr[ob, j, s] == i:
                    h = law.swap_history(self.hist[ob, j, s])
                    break
        return h

    def scratch_layout(self, p) -> tuple:
        """Where each permuted component sits in the free list buffer during a
        rebuild: float components in ``hist[nb, k, :]``, ints in ``nbr[nb, k, :]``."""
        floats, ints = p.permuted_fields()
        fl, il = [], []
        nf = ni = 0
        for fld, kind in floats:
            comps = fld.n if kind in (1, 2) else 1
            for s in (range(p.wall_slots) if kind == 2 else [0]):
                for c in range(comps):
                    fl.append((fld, kind, c, s, nf // self.hist_size, nf % self.hist_size))
                    nf += 1
        for fld, kind in ints:
            for s in (range(p.wall_slots) if kind == 3 else [0]):
                il.append((fld, kind, s, ni))
                ni += 1
        if nf > self.slots * self.hist_size or ni > self.slots:
            raise ValueError(f"{self.slots} neighbour slots cannot hold a particle's state "
                             "while reordering; use more slots")
        return fl, il

    @ti.func
    def sort_body(self, p: ti.template()):
        """Counting sort of particles by cell; inactive particles go last (pseudo
        cell ``ncell``).  ``order[k]`` is the current slot of the k-th in cell order."""
        n = p.count[None]
        ncell = self.n_cells()
        for c in range(ncell + 2):
            self.cell_count[c] = 0
        for i in range(n):
            c = ncell
            if p.flags[i] & INACTIVE == 0:
                c = self.linear_index(self.cell_coords(p.x[i]))
            self.cid[i] = c
            ti.atomic_add(self.cell_count[c], 1)
        # exclusive prefix sum over cells (serial: cells are few compared with pairs)
        total = 0
        ti.loop_config(serialize=True)
        for c in range(ncell + 1):
            self.cell_start[c] = total
            total += self.cell_count[c]
            self.cell_count[c] = 0
        self.cell_start[ncell + 1] = total
        for i in range(n):
            c = self.cid[i]
            k = self.cell_start[c] + ti.atomic_add(self.cell_count[c], 1)
            self.order[k] = i
        # sort each cell by slot: the atomic scatter order is not deterministic,
        # the summation order of forces must be
        for c in range(ncell + 1):
            a = self.cell_start[c]
            b = self.cell_start[c + 1]
            for k in range(a + 1, b):
                key = self.order[k]
                m = k - 1
                while m >= a and self.order[m] > key:
                    self.order[m + 1] = self.order[m]
                    m -= 1
                self.order[m + 1] = key
        nslab = self.n_slabs()
        per_slab = ncell // nslab
        for s in range(nslab + 1):
            self.slab_start[s] = self.cell_start[s * per_slab]
        self.n_sorted[None] = self.cell_start[ncell]

    @ti.func
    def permute_body(self, p: ti.template()):
        """Move every particle to its cell-order slot (locality for the pair loop,
        and each x-slab a contiguous range), staging through the free list buffer."""
        n = p.count[None]
        nb = 1 - self.cur[None]
        fl, il = ti.static(self.scratch_layout(p))
        for k in range(n):
            o = self.order[k]
            for e in ti.static(fl):
                if ti.static(e[1] == 0):
                    self.hist[nb, k, e[4]][e[5]] = e[0][o]
                elif ti.static(e[1] == 1):
                    self.hist[nb, k, e[4]][e[5]] = e[0][o][e[2]]
                else:
                    self.hist[nb, k, e[4]][e[5]] = e[0][o, e[3]][e[2]]
            for e in ti.static(il):
                if ti.static(e[1] == 0):
                    self.nbr[nb, k, e[3]] = e[0][o]
                else:
                    self.nbr[nb, k, e[3]] = e[0][o, e[2]]
        for k in range(n):
            for e in ti.static(fl):
                if ti.static(e[1] == 0):
                    e[0][k] = self.hist[nb, k, e[4]][e[5]]
                elif ti.static(e[1] == 1):
                    e[0][k][e[2]] = self.hist[nb, k, e[4]][e[5]]
                else:
                    e[0][k, e[3]][e[2]] = self.hist[nb, k, e[4]][e[5]]
            for e in ti.static(il):
                if ti.static(e[1] == 0):
                    e[0][k] = self.nbr[nb, k, e[3]]
                else:
                    e[0][k, e[2]] = self.nbr[nb, k, e[3]]
        for k in range(n):
            p.slot_of[p.pid[k]] = k

    @ti.func
    def list_body(self, p: ti.template(), law: ti.template(), wl: ti.template()):
        """Half neighbour list in the new slot numbering; history looked up in the
        previous list by the slots the pair had before the permutation."""
        n = p.count[None]
        ob = self.cur[None]
        nb = 1 - ob
        self.max_count[None] = 0
        for i in range(n):
            cnt = 0
            if i < self.n_sorted[None]:
                oi = self.order[i]
                xi = p.x[i]
                ri = p.radius[i]
                clump_i = p.clump[i]
                ci = self.cell_coords(xi)
                g = self.grid()
                # a loop over the stencil, not unrolled: one copy of the cell scan keeps
                # the build kernel's compile time (LLVM) a fraction of an unrolled one's
                # (18 offsets in 3D), in the same order, so the same lists
                for o in range(ti.static(len(self.stencil))):
                    off = self.stencil_offset(o)
                    cc = ci + off
                    inside = True
                    code = self.zero_image   # past a periodic face: wrap, note the image
                    shift = ti.Vector.zero(self.dtype, self.dim)
                    for d in ti.static(range(self.dim)):
                        if ti.static(self.periodic[d]):
                            k = 0
                            if cc[d] < 0:
                                k = -1
                            elif cc[d] >= g[d]:
                                k = 1
                            cc[d] -= k * g[d]
                            code += k * 3 ** d
                            for e in ti.static(range(self.dim)):
                                shift[e] += k * self.h[None][e, d]
                        elif cc[d] < 0 or cc[d] >= g[d]:
                            inside = False
                    if inside:
                        c = self.linear_index(cc)
                        for j in range(self.cell_start[c], self.cell_start[c + 1]):
                            if off[0] == 1 or j > i:
                                dx = p.x[j] - xi
                                if ti.static(self.any_periodic):
                                    dx += shift
                                reach = ri + p.radius[j] + self.skin
                                # pebbles of one clump never interact
                                same_body = clump_i >= 0 and p.clump[j] == clump_i
                                if dx.dot(dx) < reach * reach and not same_body:
                                    if cnt < self.slots:
                                        self.nbr[nb, i, cnt] = j
                                        self.hist[nb, i, cnt] = self.lookup_history(
                                            law, ob, oi, self.order[j])
                                        if ti.static(self.any_periodic):
                                            self.img[nb, i, cnt] = code
                                    cnt += 1
                p.x0[i] = xi
                # walls within reach: the step only visits these
                mask = 0
                for kw in range(wl.count[None]):
                    if wl.active[kw] != 0:
                        gap, nrm, vw = wall_contact(wl, kw, xi, ri + self.skin)
                        if gap > 0.0:
                            mask |= 1 << ti.min(kw, 31)
                p.near_walls[i] = mask
                for s in ti.static(range(p.wall_slots)):
                    kw = p.wall_id[i, s]
                    if kw >= 0 and (mask >> ti.min(kw, 31)) & 1 == 0:
                        p.wall_id[i, s] = -1
                        p.wall_hist[i, s] = ti.Vector.zero(self.dtype, self.hist_size)
            self.cnt[nb, i] = cnt
            ti.atomic_max(self.max_count[None], cnt)
        self.cur[None] = nb

    # ------------------------------------------------------------------ host side
    def previous_in_current_order(self, n: int) -> dict:
        """The list before the last build, renumbered into the slots the particles
        have now (the build permuted them): used when the build overflowed."""
        ob = 1 - int(self.cur[None])
        order = self.order.to_numpy()[:n]
        inv = np.empty(n, np.int64)
        inv[order] = np.arange(n)
        cnt, nbr, hist = (a.to_numpy()[ob][:n] for a in (self.cnt, self.nbr, self.hist))
        k = np.minimum(cnt, self.slots)
        valid = np.arange(self.slots)[None, :] < k[:, None]
        nbr_new = np.where(valid, inv[np.clip(nbr, 0, n - 1)], -1)
        return {"cnt": k[order], "nbr": nbr_new[order], "hist": hist[order]}

    def overflowed(self) -> bool:
        return int(self.max_count[None]) > self.slots

    def export(self) -> dict:
        """The live list as numpy (for regrowth, checkpoints and analysis); with a
        periodic axis also the partners' image codes (``img``, rebuilt at each build)."""
        b = int(self.cur[None])
        out = {"cnt": self.cnt.to_numpy()[b], "nbr": self.nbr.to_numpy()[b],
               "hist": self.hist.to_numpy()[b]}
        if self.any_periodic:
            out["img"] = self.img.to_numpy()[b]
        return out

    def import_previous(self, data: dict, n: int):
        """Seed the *previous* buffer with an exported list so the next build carries
        its history over (used after regrowing capacity or slots, and on resume)."""
        b = int(self.cur[None])
        cnt = np.zeros((2, self.capacity), np.int32)
        nbr = np.full((2, self.capacity, self.slots), -1, np.int32)
        hist = np.zeros((2, self.capacity, self.slots, self.hist_size))
        k = min(self.slots, data["nbr"].shape[1])
        cnt[b, :n] = np.minimum(data["cnt"][:n], k)
        nbr[b, :n, :k] = data["nbr"][:n, :k]
        hist[b, :n, :k] = data["hist"][:n, :k]
        self.cnt.from_numpy(cnt)
        self.nbr.from_numpy(nbr)
        self.hist.from_numpy(hist)
