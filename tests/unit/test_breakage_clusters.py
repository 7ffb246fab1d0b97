"""Crushable clusters and the crushing test, the parts that need no World: cluster
templates, the crushing-load criterion, the batch layout, Marsal's law fit, the
crushing case's keys and the Marsal plot."""

import numpy as np
import pytest

from tidem.breakage import clusters as C
from tidem.breakage import marsal as M
from tidem.lab.crushing import PeakDrop, arrange, crushing_load, specimen_height, specimen_size


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("n", [4, 5])
def test_compact_templates_are_touching_equal_elements_of_unit_size(dim, n):
    t = C.compact(n, dim)
    assert t.n == n and t.dim == dim
    assert specimen_size(t.positions, t.radii) == pytest.approx(1.0)
    w = t.radii**dim
    assert np.allclose((t.positions * w[:, None]).sum(0), 0.0, atol=1e-12)   # centroid at 0
    gaps = np.linalg.norm(t.positions[:, None] - t.positions[None], axis=2) - 2 * t.radii[0]
    # every element touches at least two others (rhombus, rows, tetrahedron, bipyramid)
    assert ((np.abs(gaps) < 1e-9).sum(1) >= 2).all()
    assert (gaps[~np.eye(n, dtype=bool)] > -1e-9).all()                      # no overlap


@pytest.mark.parametrize("shape", ["ellipse", "polygon"])
@pytest.mark.parametrize("dim", [2, 3])
def test_generated_aggregates_have_n_elements_without_overlap(shape, dim):
    t = C.aggregate(12, dim, shape=shape, aspect=1.5, jitter=0.1, rng=4)
    assert t.n == 12 and specimen_size(t.positions, t.radii) == pytest.approx(1.0)
    d = np.linalg.norm(t.positions[:, None] - t.positions[None], axis=2)
    gap = d - t.radii[:, None] - t.radii[None]
    assert (gap[~np.eye(12, dtype=bool)] > -1e-9).all()
    # the jittered neighbours are within the documented bonding gap 2 j / (1 - j) of a radius
    near = np.min(np.where(np.eye(12, dtype=bool), np.inf, gap / np.minimum.outer(t.radii, t.radii)), 1)
    assert near.max() <= 2 * 0.1 / 0.9 + 1e-9
    again = C.aggregate(12, dim, shape=shape, aspect=1.5, jitter=0.1, rng=4)
    assert np.array_equal(again.positions, t.positions)                       # reproducible


def test_template_and_bond_law_refuse_bad_input():
    with pytest.raises(ValueError, match="n must be 4 or 5"):
        C.compact(6)
    with pytest.raises(ValueError, match="is not one of compact4"):
        C.template("cube")
    with pytest.raises(ValueError, match="jitter must be in"):
        C.aggregate(8, jitter=0.6)
    with pytest.raises(ValueError, match="BondLaw: tensile_strength must be > 0"):
        C.BondLaw(modulus=1e9, tensile_strength=0.0)
    law = C.BondLaw(modulus=1e9, tensile_strength=2e6, d_ref=0.05, size_exponent=-0.5)
    # sigma_c = sigma_ref (d / d_ref)^beta
    assert law.strength([0.05, 0.2]) == pytest.approx([2e6, 2e6 * 4**-0.5])


def test_peak_before_the_first_major_drop():
    u = np.linspace(0.0, 1e-3, 11)
    f = np.array([0, 5, 10, 8, 12, 20, 13, 30, 5, 0, 0], float)     # 20 -> 13 is a 35 % drop
    res = crushing_load(u, f, PeakDrop(drop=0.3))
    assert res["crushed"] and res["load"] == 20 and res["displacement"] == pytest.approx(5e-4)
    assert crushing_load(u, f, PeakDrop(drop=0.5))["load"] == 30          # 20 -> 13 is no major drop
    # a first touch before the platens closed min_strain of the height does not count
    touch = np.array([0, 9, 0, 4, 8, 12, 16, 20, 10, 0, 0], float)
    assert crushing_load(u, touch, PeakDrop(0.3, min_strain=0.0), height=0.01)["load"] == 9
    assert crushing_load(u, touch, PeakDrop(0.3, min_strain=0.02), height=0.01)["load"] == 20
    rising = crushing_load(u, np.arange(11.0))
    assert not rising["crushed"] and rising["load"] == 10
    with pytest.raises(ValueError, match="drop must be in"):
        PeakDrop(drop=1.0)


def test_arrange_gives_each_station_its_own_platens_and_keeps_specimens_apart():
    t = C.compact(5, 2)
    specs = [t.scaled(d) for d in (0.1, 0.025, 0.05, 0.05)]
    lay = arrange(specs, 2, station_tolerance=None)
    assert len(lay.stations) == 4 and [len(s.members) for s in lay.stations] == [1, 1, 1, 1]
    shared = arrange(specs, 2)                      # the two 5 cm stones share a station
    assert sorted(len(s.members) for s in shared.stations) == [1, 1, 2]
    boxes = [((x - r[:, None]).min(0), (x + r[:, None]).max(0)) for x, r in zip(lay.positions, lay.radii)]
    for k, (lo, hi) in enumerate(boxes):
        assert abs(lo[1] + hi[1]) < 1e-12                     # centred on the mid-plane
        assert np.all(lo >= lay.domain[0]) and np.all(hi <= lay.domain[1])
        for lo2, hi2 in boxes[k + 1:]:
            assert hi[0] < lo2[0] or hi2[0] < lo[0]          # rows apart along x
    assert specimen_height(lay.positions[0], lay.radii[0], 1) == pytest.approx(
        specimen_height(specs[0][0], specs[0][1], 1))
    assert lay.parts == [[5], [5], [5], [5]]
    # Marsal's three stones: one specimen of three bodies in a row, apart
    marsal = arrange([[t.scaled(0.05)] * 3], 2)
    assert marsal.parts == [[5, 5, 5]]
    x = marsal.positions[0][:, 0]
    assert x[:5].max() < x[5:10].min() and x[5:10].max() < x[10:].min()


def test_marsal_fit_recovers_a_power_law_and_the_similarity_exponent():
    d = np.array([0.025, 0.05, 0.1, 0.025, 0.05, 0.1])
    p = 4.0e5 * d**1.45 * np.array([1.0, 1.0, 1.0, 1.02, 0.98, 1.01])
    fit = M.fit_marsal(d, p)
    assert fit.exponent == pytest.approx(1.45, abs=0.02) and fit.eta == pytest.approx(4e5, rel=0.08)
    assert fit.r2 > 0.99
    with pytest.raises(ValueError, match="at least two sizes"):
        M.fit_marsal([0.05, 0.05], [1.0, 2.0])
    # P = k sigma_c d^e: e = 2 for spheres and slabs, 1 for disks per metre (module docstring)
    assert M.size_exponent_for(1.3, 3) == pytest.approx(-0.7)
    assert M.size_exponent_for(1.3, 2, "size") == pytest.approx(-0.7)
    assert M.size_exponent_for(1.3, 2) == pytest.approx(0.3)
    assert M.MarsalLaw(2.0, 1.5).load(4.0) == pytest.approx(16.0)


def test_material_file_round_trip(tmp_path):
    law = C.BondLaw(modulus=1e9, tensile_strength=3e6, size_exponent=-0.4, gap=0.2)
    cal = {"law": law, "target": M.MarsalLaw(5e5, 1.3), "fit": M.MarsalLaw(4.9e5, 1.31, 0.999),
           "converged": True, "dim": 2, "thickness": "size", "sizes": np.array([0.025, 0.05]),
           "loads": np.array([4e3, 1e4])}
    M.write_material(tmp_path / "m.yaml", cal, {"name": "rock", "density": 2650, "kn": 1e9})
    material, again = M.read_material(tmp_path / "m.yaml")
    assert again == law and material["name"] == "rock" and material["kn"] == 1e9
    (tmp_path / "bad.yaml").write_text("bond: {modulus: 1.0}\n")
    with pytest.raises(ValueError, match="not a cluster material file"):
        M.read_material(tmp_path / "bad.yaml")


@pytest.mark.parametrize("override, fragment", [
    ("test.marsal.exponent=null", "test.marsal.exponent: give both eta and exponent"),
    ("test.cluster.kind=cube", "test.cluster.kind"),
    ("test.material=rok", "did you mean 'rock'?"),
    ("test.sizes=[0.05,-0.1]", "test.sizes[1]"),
])
def test_crushing_case_keys_are_checked_with_their_path(override, fragment):
    from tidem.cases import load_case
    from tidem.io import CaseError

    with pytest.raises(CaseError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        load_case("crushing_cluster_2d", [override])


def test_crushing_case_has_no_specimen_and_other_tests_need_one():
    from tidem.cases import load_case
    from tidem.io import CaseError

    case = load_case("crushing_cluster_2d")
    assert case["specimen"] is None and case["test"]["material"] == "rock"
    assert case["test"]["sizes"] == [0.025, 0.05, 0.1]                # Marsal's sizes
    data = {"name": "x", "dim": 2, "materials": [{"name": "rock", "density": 2650, "kn": 1e9}],
            "test": {"type": "crushing", "bond": {"modulus": 1e9, "tensile_strength": 1e6}},
            "specimen": {"size": [0.1, 0.1], "psd": {"type": "uniform", "rmin": 1e-3, "rmax": 2e-3},
                         "porosity": 0.2}}
    with pytest.raises(CaseError, match="specimen: a crushing test makes its own specimens"):
        load_case(data)
    data["test"] = {"type": "biaxial", "sigma3": 1e5}
    del data["specimen"]
    with pytest.raises(CaseError, match="specimen: required key missing"):
        load_case(data)


def test_marsal_plot(tmp_path):
    pytest.importorskip("matplotlib")
    from tidem.io import plot_marsal

    d = np.array([0.025, 0.05, 0.1])
    path = plot_marsal(tmp_path / "m.png", d, 5e5 * d**1.3, {"fit": (5e5, 1.3)},
                       crushed=[True, True, False], figsize=(4, 3), dpi=50)
    assert path.stat().st_size > 0
    with pytest.raises(ValueError, match="must be > 0"):
        plot_marsal(tmp_path / "bad.png", d, [1.0, 0.0, 1.0])
