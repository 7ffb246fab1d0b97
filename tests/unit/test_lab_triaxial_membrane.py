"""Membrane stiffness of the triaxial cell: the particle-membrane contact is the
asked fraction of the particle-platen contact, under each stiffness mode of the
engine's pair table (tidem.core.contact.linear: harmonic mean for contact and
modulus stiffness, series for PFC ball stiffness)."""

import numpy as np
import pytest

pytest.importorskip("taichi")


def _materials(mode: str):
    from tidem.core.world import Material

    if mode == "modulus":
        grain = Material("grain", 2650.0, stiffness="modulus", modulus=3.85e9, stiffness_ratio=1.5)
        wall = Material("wall", 2650.0, stiffness="modulus", modulus=1.0e10, stiffness_ratio=1.5,
                        friction=0.0)
    else:
        grain = Material("grain", 2650.0, kn=1e6, ks=4e5, stiffness=mode)
        wall = Material("wall", 2650.0, kn=3e6, ks=2e6, stiffness=mode, friction=0.0)
    return grain.resolved(), wall.resolved()


@pytest.mark.parametrize("mode", ["contact", "series", "modulus"])
@pytest.mark.parametrize("fraction", [0.05, 0.5, 1.0])
def test_membrane_contact_is_the_fraction_of_the_rigid_wall(mode, fraction):
    from tidem.core.contact.linear import contact_stiffness_np, pair_table
    from tidem.core.world import Material
    from tidem.lab.triaxial import membrane_props

    grain, wall = _materials(mode)
    props = membrane_props(grain, wall, fraction)
    base = {k: wall[k] for k in ("density", "friction", "stiffness")}
    membrane = Material("membrane", **{**base, **props}).resolved()
    tab = pair_table([grain, wall, membrane])
    r = np.array([4e-3, 4e-3])
    kn, ks = contact_stiffness_np(tab, np.array([0, 0]), np.array([1, 2]), r, np.zeros(2))
    assert kn[1] / kn[0] == pytest.approx(fraction, rel=1e-12)
    assert ks[1] / ks[0] == pytest.approx(fraction, rel=1e-12)


def test_membrane_stiffness_out_of_reach():
    from tidem.lab.triaxial import membrane_props

    grain, wall = _materials("contact")
    with pytest.raises(ValueError, match="must be > 0"):
        membrane_props(grain, wall, 0.0)
    with pytest.raises(ValueError, match="no wall stiffness"):
        membrane_props(grain, wall, 3.0)     # beyond twice the particle's own kn
