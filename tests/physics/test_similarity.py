"""Check: similarity (dimensional analysis) of the servo-controlled compression tests.

Expected difference: exactly zero.

A quasi-static test of grains with the linear contact law has no length of its own but the
grains': a unit-thickness disk's kn (N/m per metre of thickness) is a stress, so the 2D
dimensionless groups are kn / sigma3, ks / kn, mu, the porosity, box / d and the inertial
number of the strain rate; in 3D kn / (sigma3 d) takes the place of the first.  Scaling every
length of a case (the box and the grain radii) by s leaves them all unchanged in 2D at the
same kn, and in 3D with kn times s: the curves q(eps1) and eps_v(eps1) must be the same.

With s = 2 each scaled quantity is a power-of-two multiple of the unscaled one (positions and
radii s, masses s^dim, forces s^(dim - 1), the critical time step sqrt(m / k) s, the strain
rate of the inertial number 1 / s), which floating point represents exactly, so every
operation of the run — sample preparation by radius expansion, densification,
consolidation, the wall servo, shearing — scales exactly and the curves agree bit for bit.
A hidden absolute scale (a tolerance in metres, a force cap in newtons, a fixed time, a
gravity) would show as a difference.

This is why the gap diagnosis cannot find grain-size up-scaling at a fixed sample size
(seed 002) beyond a recalibration (docs/gap.md): up-scaling by s is the same as kn / s in
3D (nothing in 2D) and a box s times smaller, and kn is a base parameter.
"""
import numpy as np
import pytest

from physics_helpers import report

S = 2.0
SIGMA3 = 100.0e3


def _lab(dim: int, s: float) -> dict:
    if dim == 2:   # 72 disks (gap_biaxial_2d_dem --smoke's box)
        specimen = {"shape": "box", "size": [0.012 * s, 0.024 * s], "porosity": 0.2}
        kn, test = 5.0e7, {"type": "biaxial", "membrane": 0.05}
    else:          # 120 spheres in a cube of six walls
        specimen = {"shape": "box", "size": [0.010 * s] * 3, "count": 120}
        kn, test = 2.0e5 * s, {"type": "triaxial_cube"}
    specimen.update(psd={"type": "uniform", "rmin": 0.8e-3 * s, "rmax": 1.2e-3 * s}, method="expansion",
                    recipe="dense")
    test.update(sigma3=[SIGMA3], strain_rate="auto", inertial_number=2.0e-3, max_strain=0.002, ramp_steps=100)
    return {"name": f"similarity_{dim}d", "dim": dim, "seed": 1, "arch": "cpu",
            "engine": {"local_damping": 0.7},
            "materials": [{"name": "sand", "density": 2650, "kn": kn, "ks": 0.5 * kn, "friction": 0.5}],
            "specimen": specimen, "test": test,
            "output": {"history_every": 50, "snapshots": False, "plots": False}}


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_scaled_case_gives_the_same_curves(arch, dim):
    if arch != "cpu":
        pytest.skip("bitwise equality is a property of the CPU backend "
                    "(the GPU pair loop adds forces atomically, in no fixed order)")
    from tidem.calibrate.simulator import LabSimulator
    from tidem.io import load_case

    runs = []
    for s in (1.0, S):
        case = load_case(_lab(dim, s))
        result = LabSimulator(case, arch=arch)({})
        runs.append((result["n_particles"], result["curves"][0]))
    (n1, a), (n2, b) = runs
    diff = {k: float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))) for k in ("eps1", "q", "eps_v")}
    report(f"similarity {dim}D, lengths x {S:g}" + (f", kn x {S:g}" if dim == 3 else ""), particles=n1,
           points=len(a["q"]), q_end_kPa=a["q"][-1] / 1e3, eps_v_end=a["eps_v"][-1],
           **{f"max_abs_diff_{k}": v for k, v in diff.items()})
    assert n1 == n2 and len(a["q"]) == len(b["q"]) > 3
    assert a["q"][-1] > 0.3 * SIGMA3 and abs(a["eps_v"][-1]) > 0.0     # it was sheared: a real test
    assert diff == {"eps1": 0.0, "q": 0.0, "eps_v": 0.0}
