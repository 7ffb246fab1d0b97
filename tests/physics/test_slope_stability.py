"""A cohesionless slope stands below its friction angle and fails above it; the
bulk strength-reduction FoS is tan(phi) / tan(beta).

The material of the first test: disks of radius ratio 1.5, contact friction 0.5,
compacted to a porosity of about 0.2 — the material of the biaxial_2d case, whose
biaxial tests measure phi_peak = 29-32 deg and a Mohr-Coulomb envelope of
25.5-28 deg (docs/lab/biaxial.md).  An infinite cohesionless slope stands for
beta < phi and slides for beta > phi (FoS = tan(phi) / tan(beta)): at 15 deg (FoS
about 2) the slope stands, at 60 deg (FoS about 0.3) it fails.  One fill is built
and saved; every slope is carved from it (one compilation).

The FoS tests reduce the bulk strength (tidem.stability.bulk): trial F sets the
contact friction to the mu_F with tan(phi(mu_F)) = tan(phi(0.8)) / F, from the
table phi(mu) that biaxial tests of the same disks at the fill's porosity measured
(tidem/data/stability/phi_of_mu_disks.json, scripts/measure_phi_table.py).  Slow:
a larger fill, several trials each.

Run with ``-s`` for the measured values ([verify] lines).
"""

from importlib.resources import files

import numpy as np
import pytest

from tidem.generate import psd_from_spec
from tidem.stability import criteria as C
from tidem.stability.slope import FillSpec, build_fill, judge, slope_profile
from tidem.stability.bulk import PhiTable
from tidem.stability.strength import infinite_slope_fos, strength_reduction

TH = C.Thresholds(window_steps=2000)      # a short momentum window for a small fill


@pytest.fixture(scope="module")
def fill(arch):
    spec = FillSpec(width=0.6, height=0.3, psd=psd_from_spec({"type": "uniform", "rmin": 0.012,
                                                              "rmax": 0.018}),
                    material={"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.5,
                              "damping_ratio": 0.3},
                    porosity=0.18, settle_steps=2000, relax_steps=100, arch=arch, runout=0.3)
    f = build_fill(spec)
    f.saved = f.save()
    yield f
    f.world.destroy()


def _slope(fill, beta):
    fill.restore(fill.saved)
    fill.carve(slope_profile(0.27, beta, crest_x=0.6 - 0.27 / np.tan(np.radians(beta))),
               settle_steps=1000)
    release = fill.release()
    return judge(fill, TH, max_steps=8000, check_every=500, release=release)


@pytest.mark.slow   # builds and settles a 300-disk fill, then two carved slopes: minutes cold
def test_slope_stands_well_below_phi_and_fails_well_above(fill):
    gentle, steep = _slope(fill, 15.0), _slope(fill, 60.0)
    print(f"[verify] slope 15 deg: {gentle.verdict} (FoS tan28/tan15 = "
          f"{infinite_slope_fos(28, 15):.2f}); 60 deg: {steep.verdict} (displaced ratio "
          f"{steep.displaced_ratio:.3f}, FoS {infinite_slope_fos(28, 60):.2f})")
    assert gentle.verdict == "stable"
    assert gentle.last["shallow_ratio"] < 0.03 and gentle.displaced_ratio == 0.0
    assert steep.verdict == "failed"
    assert steep.displaced_ratio > TH.failed_mass_ratio


# ---------------------------------------------------------------- bulk strength reduction
# The fill of the FoS test: the disks of scripts/measure_phi_table.py's table
# (tidem/data/stability/phi_of_mu_disks.json), 2.0 m x 0.6 m, contact friction 0.8,
# and its 0.5 m slope: 20 mean diameters high.  Half that size (a 0.25 m slope, 10
# diameters) stood at 20 deg down to contact frictions whose bulk angle is 15 deg
# (F = 1.7, +40 %), where the slope twice as high fails within 3,500 steps
# (scripts/slope_low_friction.py, docs/slope.md).
MU0 = 0.8
SCALE = 2.0
WIDTH, HEIGHT, SLOPE_H = 1.0 * SCALE, 0.3 * SCALE, 0.25 * SCALE
PSD = {"type": "uniform", "rmin": 0.010, "rmax": 0.015}
MATERIAL = {"name": "rock", "density": 2650.0, "kn": 1e6, "friction": MU0, "damping_ratio": 0.3}
FOS_TH = C.Thresholds(window_steps=3000)


@pytest.fixture(scope="module")
def fos_fill(arch):
    spec = FillSpec(width=WIDTH, height=HEIGHT, psd=psd_from_spec(PSD), material=dict(MATERIAL),
                    porosity=0.18, settle_steps=3000, relax_steps=100, arch=arch, runout=HEIGHT)
    f = build_fill(spec)
    f.saved = f.save()
    yield f
    f.world.destroy()


def _table():
    return PhiTable.read(files("tidem") / "data" / "stability" / "phi_of_mu_disks.json")


@pytest.mark.slow   # builds a 500-disk fill (reused by the FoS tests)
def test_the_table_was_measured_on_this_fill(fos_fill):
    # the biaxial sample of the table: same disks, material and target porosity, made as
    # the fill is (densified frictionless, then the material's friction); its porosity
    # after consolidation, measured as the fill's (the box one largest diameter inside
    # the walls), is the fill's within 0.01
    c = _table().conditions
    assert all(c["psd"][k] == v for k, v in PSD.items())
    for key in ("density", "kn", "damping_ratio", "friction"):
        assert c["material"][key] == MATERIAL[key]
    assert c["porosity_target"] == fos_fill.spec.porosity
    n_fill = fos_fill.report["porosity_settled"]
    print(f"[verify] porosity: fill {n_fill:.4f} (settled, inner box), biaxial sample "
          f"{c['porosity_inner']:.4f} (inner box; {c['porosity_prepared']:.4f} within its "
          f"walls) consolidated to {c['sigma3'] / 1e3:.2f} kPa")
    assert abs(n_fill - c["porosity_inner"]) < 0.01


@pytest.mark.slow   # strength reduction of a 1,000-disk slope: 3-4 minutes an angle here
@pytest.mark.parametrize("beta", [15.0, 20.0])
def test_bulk_strength_reduction_fos_is_tan_phi_over_tan_beta(fos_fill, beta):
    # Expected: FoS = tan(phi) / tan(beta), the dry cohesionless infinite slope; phi is the
    # peak bulk friction angle of the fill's material at mu = 0.8, measured by the biaxial
    # tests of the table (scripts/measure_phi_table.py: same disks, porosity 0.18, at the
    # fill's mid-height stress).  The slope is 0.5 m high, its toe at the fill's front.
    table = _table()
    phi = float(table.phi_deg(MU0))
    fill = fos_fill
    fill.restore(fill.saved)
    fill.carve(slope_profile(SLOPE_H, beta, crest_x=WIDTH - SLOPE_H / np.tan(np.radians(beta))),
               settle_steps=1000)
    res = judge(fill, FOS_TH, max_steps=30000, check_every=500, release=fill.release())
    assert res.verdict == "stable"
    # every trial from the released slope (restart): trials continued from each other let
    # the face ravel a little at each reduction and flatten, so a slope stood to F = 1.65 at
    # 20 deg and failed at 1.35 at 15 deg
    # a trial stops once stable (after the 3,000-step window) or failed; one still moving
    # at its end ("unstable") counts as failure, so it runs long enough for this slope to
    # settle after the reduction (at 16,000 steps the 15 deg slope was unstable at F = 1.2)
    # the friction of each trial lowered over 4,000 steps and held 4,000 more before the
    # displacements are measured: the packing settles to its new friction (0.2 diameters
    # at F = 1.3, enough to be judged failed when measured from the drop), and the trial
    # fails only when the slope then goes on moving.  Measured: 15 deg 1.475 (-12 %),
    # 20 deg 1.275 (+3 %); with the friction dropped at once and judged from the drop
    # both failed at F = 1.3 (15 deg -24 %) (docs/slope.md)
    fos = strength_reduction(fill, FOS_TH, step=0.1, max_factor=3.0, refine=1, trial_steps=40000,
                             mode="bulk", table=table, restart=True, ramp_steps=4000,
                             settle_steps=4000)
    expected = infinite_slope_fos(phi, beta)
    print(f"[verify] bulk strength reduction at {beta:g} deg: FoS {fos['fos']:.3f} in "
          f"{[round(v, 3) for v in fos['bracket']]}, tan({phi:.2f})/tan({beta:g}) = "
          f"{expected:.3f} ({100 * (fos['fos'] / expected - 1):+.1f} %); contact-friction "
          f"factor at failure {fos['contact']['fos']}, bulk angle at failure "
          f"{fos['bulk']['phi_at_failure_deg']:.2f} deg; trials {fos['trials']}")
    assert fos["bracket"][1] is not None
    assert fos["fos"] == pytest.approx(expected, rel=0.15)
    # the contact friction alone would have to be divided by more (interlocking; None:
    # failed at the table's end, mu_F = 0)
    assert fos["contact"]["fos"] is None or fos["contact"]["fos"] > fos["fos"]
    assert fill.world.materials[fill.world.material_id("rock")]["friction"] == MU0


@pytest.mark.slow   # two small biaxial tests, a minute
def test_measure_mode_makes_the_table_of_the_fill(tmp_path, arch):
    # phi_table: measure in a slope case: biaxial tests of the fill's material at its
    # porosity; the bulk angle grows with the contact friction (disks at mu = 0 keep one
    # above zero: interlocking) and the table is written beside the summary
    from types import SimpleNamespace

    from tidem.cases import load_case
    from tidem.stability.cases import phi_table

    case = load_case({"name": "s", "material": dict(MATERIAL), "arch": arch,
                      "fill": {"width": 1.0, "height": 0.3, "psd": PSD},
                      "slope": {"height": 0.25, "angle": 20},
                      "strength_reduction": {"enabled": True, "phi_frictions": [0.0],
                                             "phi_sample": 8.0, "phi_max_strain": 0.06}})
    spec = SimpleNamespace(material=dict(MATERIAL), psd=psd_from_spec(PSD), contact="linear")
    fill = SimpleNamespace(spec=spec, world=SimpleNamespace(arch=arch))
    table = phi_table(case, fill, tmp_path, log=print)
    assert table.mu.tolist() == [0.0, MU0] and (tmp_path / "phi_table.json").is_file()
    phi0, phi1 = table.phi
    print(f"[verify] measure: phi_peak(0) = {phi0:.1f} deg, phi_peak({MU0}) = {phi1:.1f} deg")
    assert 0.0 < phi0 < phi1 < 45.0
    assert PhiTable.read(tmp_path / "phi_table.json").conditions["sigma3"] == pytest.approx(
        0.82 * 2650 * 9.81 * 0.15)
