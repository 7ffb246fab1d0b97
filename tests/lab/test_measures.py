"""Lab measures and preparation geometry (pure numpy: no compute backend)."""
import math

import numpy as np
import pytest

from tidem.lab import measures as M


def test_strains_are_compression_positive():
    assert M.engineering_strain(0.9, 1.0) == pytest.approx(0.1)
    # seed 001 eq. 6: (L - L0) / ((L0 + L) / 2), sign turned: 0.1 / 0.95
    assert M.midpoint_strain(0.9, 1.0) == pytest.approx(0.1 / 0.95)
    assert M.midpoint_strain(1.1, 1.0) == pytest.approx(-0.1 / 1.05)
    assert M.volumetric_strain(0.97, 1.0) == pytest.approx(0.03)


def _chain_between_walls(force=3.0, r=0.5, height=2.0):
    """Two disks in a row pressed by two vertical walls with force F: the
    Love-Weber sum over pair and wall contacts is F * 4r, the box is 4r x h."""
    x = np.array([[r, 1.0], [3 * r, 1.0]])
    cf = {"i": np.array([0]), "j": np.array([1]), "normal": np.array([[1.0, 0.0]]),
          "branch": np.array([[2 * r, 0.0]]), "force": np.array([[force, 0.0]]),
          "wall_particle": np.array([0, 1]), "wall": np.array([0, 1]),
          "wall_force": np.array([[-force, 0.0], [force, 0.0]]),
          "wall_point": np.array([[0.0, 1.0], [4 * r, 1.0]]), "wall_centre": x}
    return cf, 4 * r * height


def test_love_weber_with_walls_equals_the_wall_stress():
    cf, volume = _chain_between_walls(force=3.0, r=0.5, height=2.0)
    s = M.love_weber_stress(cf, volume, 2)
    # sigma_xx = F / h (the wall stress, seed 001 eq. 5); nothing vertical
    assert s[0, 0] == pytest.approx(M.wall_stress(3.0, 2.0))
    assert s[1, 1] == pytest.approx(0.0) and s[0, 1] == pytest.approx(0.0)
    inner = M.love_weber_stress(cf, volume, 2, walls=False)
    assert inner[0, 0] == pytest.approx(0.5 * s[0, 0])   # the boundary layer is missing


def test_love_weber_needs_the_wall_centres():
    cf, volume = _chain_between_walls()
    del cf["wall_centre"]
    with pytest.raises(ValueError, match="wall_centre"):
        M.love_weber_stress(cf, volume, 2)


def _two_clumps_between_walls(force=3.0, r=0.5, height=2.0):
    """Two rigid clumps of two pebbles each in a row (pebbles at x = r, 3r | 5r,
    7r) pressed by two vertical walls with force F: one pebble pair touches
    between the clumps, the pebbles inside a clump carry the force without a
    contact.  The box is 8r x h."""
    x = np.array([[r, 1.0], [3 * r, 1.0], [5 * r, 1.0], [7 * r, 1.0]])
    cf = {"i": np.array([1]), "j": np.array([2]), "normal": np.array([[1.0, 0.0]]),
          "branch": np.array([[2 * r, 0.0]]), "force": np.array([[force, 0.0]]),
          "wall_particle": np.array([0, 3]), "wall": np.array([0, 1]),
          "wall_force": np.array([[-force, 0.0], [force, 0.0]]),
          "wall_point": np.array([[0.0, 1.0], [8 * r, 1.0]]), "wall_centre": x[[0, 3]]}
    grains = {"of": np.array([0, 0, 1, 1]), "centre": np.array([[2 * r, 1.0], [6 * r, 1.0]])}
    return cf, grains, 8 * r * height


def test_love_weber_of_rigid_clumps_equals_the_wall_stress():
    # branches between clump centres (Christoffersen et al. 1981 over rigid bodies):
    # F 4r from the pair plus F 2r from each wall, F 8r / (8r h) = F / h, the wall
    # stress; pebble centres as branch ends would leave out the forces inside the
    # clumps and give half of it
    cf, grains, volume = _two_clumps_between_walls(force=3.0, r=0.5, height=2.0)
    gc = M.grain_contacts(cf, grains)
    s = M.love_weber_stress(gc, volume, 2)
    assert s[0, 0] == pytest.approx(M.wall_stress(3.0, 2.0))
    assert s[1, 1] == pytest.approx(0.0) and s[0, 1] == pytest.approx(0.0)
    assert M.love_weber_stress(cf, volume, 2)[0, 0] == pytest.approx(0.5 * s[0, 0])
    assert gc["gi"].tolist() == [0] and gc["gj"].tolist() == [1]
    assert gc["wall_grain"].tolist() == [0, 1]
    assert cf["branch"][0, 0] == 1.0        # the input is left as it was


def test_grain_contacts_count_touching_grains_once():
    # grains 0 and 1 touch at two pebble pairs, 1 and 2 at one, grain 3 at none
    gi, gj = np.array([0, 1, 1]), np.array([1, 0, 2])
    assert M.grain_contact_counts(gi, gj, 4).tolist() == [1, 2, 1, 0]
    assert M.grain_contact_counts(np.zeros(0, int), np.zeros(0, int), 3).tolist() == [0, 0, 0]
    # rattlers of seed 003 eq. 10 by grain volume: grains 0, 2, 3 have fewer than 2
    assert M.effective_porosity_of([1.0, 2.0, 3.0, 4.0], [1, 2, 1, 0], 20.0) == pytest.approx(0.9)


def test_coordination_and_rattlers():
    counts = np.array([0, 1, 2, 3, 4, 2])
    assert M.coordination_number(counts) == pytest.approx(12 / 6)
    # seed 003 eq. 9: (2C - N1) / (Np - N1 - N0) = (12 - 1) / (6 - 1 - 1)
    assert M.effective_coordination_number(counts) == pytest.approx(11 / 4)
    cf = {"i": np.array([0, 0, 1]), "j": np.array([1, 2, 2]), "wall_particle": np.array([3])}
    assert M.contact_counts(cf, 4).tolist() == [2, 2, 2, 0]
    assert M.contact_counts(cf, 4, walls=True).tolist() == [2, 2, 2, 1]


def test_porosity_and_effective_porosity():
    r = np.array([1.0, 1.0, 0.5])
    v = math.pi * (1 + 1 + 0.25)
    volume = 10.0
    assert M.porosity(r, volume, 2) == pytest.approx(1 - v / volume)
    # seed 003 eq. 10: the rattler (fewer than 2 contacts) counts as void
    assert M.effective_porosity(r, [2, 3, 1], volume, 2) == pytest.approx(1 - 2 * math.pi / volume)
    assert M.void_ratio(0.2) == pytest.approx(0.25)


def test_fabric():
    theta = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    iso = np.column_stack([np.cos(theta), np.sin(theta)])
    assert np.allclose(M.fabric_tensor(iso), 0.5 * np.eye(2))
    assert M.fabric_anisotropy(M.fabric_tensor(iso)) == pytest.approx(0.0, abs=1e-12)
    along_x = np.tile([1.0, 0.0], (5, 1))
    assert M.fabric_anisotropy(M.fabric_tensor(along_x)) == pytest.approx(2.0)


def test_inertial_number_and_means():
    # seed 003: I = rate d sqrt(rho / p)
    assert M.inertial_number(1e-3, 0.01, 2500.0, 1e5) == pytest.approx(1e-5 * math.sqrt(0.025))
    assert M.mean_stress(3.0, 1.0, 2) == pytest.approx(2.0)
    assert M.mean_stress(3.0, 1.0, 3) == pytest.approx(5.0 / 3.0)
    assert M.principal_stresses(np.array([[1.0, 0.0], [0.0, 2.0]])).tolist() == [2.0, 1.0]


def test_cuboid_to_cylinder_keeps_area():
    from tidem.generate.prep import cuboid_to_cylinder

    rng = np.random.default_rng(0)
    radius = 2.0
    half = 0.5 * radius * math.sqrt(math.pi)     # square of the disk's area
    n = 200_000
    x = np.column_stack([rng.uniform(-half, half, n), rng.uniform(-half, half, n),
                         rng.uniform(0, 1, n)]) + np.array([5.0, -1.0, 0.0])
    y = cuboid_to_cylinder(x, (5.0, -1.0, 0.0), radius)
    rho = np.hypot(y[:, 0] - 5.0, y[:, 1] + 1.0)
    assert rho.max() <= radius * (1 + 1e-12)
    assert np.array_equal(y[:, 2], x[:, 2])
    # equal-area map: uniform in the square -> uniform in the disk
    for frac in (0.25, 0.5, 0.9):
        assert np.mean(rho < radius * math.sqrt(frac)) == pytest.approx(frac, abs=0.005)
    angle = np.arctan2(y[:, 1] + 1.0, y[:, 0] - 5.0)
    assert np.histogram(angle, bins=8)[0].min() > 0.97 * n / 8
