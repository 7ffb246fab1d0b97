"""Helpers of the physics verification tests (imported by the test modules)."""
import math

import numpy as np

RHO = 2500.0     # kg/m^3, every test
RADIUS = 0.01    # m


def mass_of(dim: int, r: float = RADIUS, rho: float = RHO) -> float:
    """Sphere (3D) or disk of unit thickness (2D), as tidem.World.add_particles."""
    return rho * 4.0 / 3.0 * math.pi * r**3 if dim == 3 else rho * math.pi * r**2


def inertia_factor(dim: int) -> float:
    """I / (m r^2): 2/5 for a solid sphere, 1/2 for a solid disk."""
    return 0.4 if dim == 3 else 0.5


def vec(dim: int, *xyz) -> np.ndarray:
    """A point or vector; the 2D version drops the third component."""
    return np.asarray(xyz[:dim], float)


def cross2(dim: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b as the engine stores angular quantities: a 1-vector in 2D."""
    if dim == 2:
        return np.array([a[0] * b[1] - a[1] * b[0]])
    return np.cross(a, b)


def spin_velocity(dim: int, w: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """Velocity w x arm of a point at ``arm`` from the centre (2D: w is a 1-vector)."""
    if dim == 2:
        return np.array([-w[0] * arm[1], w[0] * arm[0]])
    return np.cross(w, arm)


def report(tag: str, **values) -> None:
    """One line of measured values (visible with pytest -s)."""
    parts = []
    for k, v in values.items():
        parts.append(f"{k}={v:.6g}" if isinstance(v, (float, np.floating)) else f"{k}={v}")
    print(f"[verify] {tag}: " + " ".join(parts))


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# ---------------------------------------------------------------- settled packing
# Shared by test_settle.py (checks 6, 7) and test_determinism.py (checks 8, 9): the
# reference runs are made once per session (conftest.settled) and compared with
# repeated and interleaved runs of the very same set-up and call sequence.
SETTLE_TAU = 2.0e-3                  # s, sqrt(m / kn): overlaps ~2 % of r at the bottom
SETTLE_LAYOUT = {3: ((7, 7, 6), (0.168, 0.168, 0.3)), 2: ((18, 12), (0.432, 0.4))}
SETTLE_CHUNK = 250                   # steps per run() call
SETTLE_TIME = 0.8                    # s of deposition
SETTLE_DET_CHUNKS = 4                # chunks compared by the determinism checks
SETTLE_LOCAL_DAMPING = 0.3
ENERGY_TERMS = ("kinetic", "strain", "potential", "friction", "dashpot", "local_damping",
                "viscous_damping", "rolling_friction", "bond_break")


def total_energy(e: dict) -> float:
    """kinetic + strain + potential + every dissipation: constant when walls are fixed."""
    return sum(e[k] for k in ENERGY_TERMS)


def build_settle(dim: int, seed: int = 11, contact: str = "linear", **material):
    """A few hundred grains (radii 0.9-1 r) on a jittered loose lattice above the floor
    of a box; frictionless side walls so that the floor carries the whole weight.
    ``seed`` drives the numpy generator of the lattice jitter, radii and velocities
    (the process-wide tidem seed is left alone: other tests depend on it).
    ``contact`` and ``material`` (extra material keys, e.g. rolling_friction) select
    another contact law for the same set-up."""
    import tidem

    counts, size = SETTLE_LAYOUT[dim]
    size = np.asarray(size, float)
    m = mass_of(dim)
    kn = m / SETTLE_TAU**2
    g = np.zeros(dim)
    g[-1] = -9.81
    w = tidem.World(dim=dim, domain=(np.zeros(dim), size), gravity=g,
                    local_damping=SETTLE_LOCAL_DAMPING, capacity=512, contact=contact)
    w.add_material("grain", density=RHO, kn=kn, friction=0.5, restitution=0.5, **material)
    w.add_material("base", density=RHO, kn=kn, friction=0.5, restitution=0.5, **material)
    w.add_material("side", density=RHO, kn=kn, friction=0.0, restitution=0.5, **material)
    rng = np.random.default_rng(seed)
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, dim)
    pitch = size[:-1] / np.asarray(counts[:-1])
    x = np.zeros((len(idx), dim))
    x[:, :-1] = (idx[:, :-1] + 0.5) * pitch + rng.uniform(-0.05, 0.05, (len(idx), dim - 1)) * RADIUS
    x[:, -1] = 1.05 * RADIUS + idx[:, -1] * 2.2 * RADIUS
    radii = RADIUS * rng.uniform(0.9, 1.0, len(idx))
    v = rng.normal(0.0, 0.05, x.shape)
    w.add_particles(x, radii, material="grain", velocities=v)
    base = w.add_plane(np.zeros(dim), np.eye(dim)[-1], material="base")
    for a in range(dim - 1):
        w.add_plane(np.zeros(dim), np.eye(dim)[a], material="side")
        w.add_plane(size, -np.eye(dim)[a], material="side")
    return w, base


def state_of(w) -> dict:
    return {"x": w.positions, "v": w.velocities, "w": w.angular_velocities}
