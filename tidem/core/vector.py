"""Small vector helpers shared by the step kernels (2D: angular quantities are 1-vectors)."""
import taichi as ti


@ti.func
def cross_wr(w, r):
    """Angular velocity times lever arm (2D: w is a 1-vector)."""
    if ti.static(r.n == 2):
        return ti.Vector([-w[0] * r[1], w[0] * r[0]])
    else:
        return w.cross(r)


@ti.func
def cross_rf(r, f):
    """Moment of a force about the centre (2D: a 1-vector)."""
    if ti.static(r.n == 2):
        return ti.Vector([r[0] * f[1] - r[1] * f[0]])
    else:
        return r.cross(f)
