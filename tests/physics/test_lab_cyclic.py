"""Cyclic triaxial loading (tidem.lab.cyclic), seed 003 §2.4, reduced: 386 frictional
spheres in a cylinder, P = 200 kPa, S_L = 0.5, U_a = 1 (q between 0 and half the
monotonic peak, which a Triaxial measures on a copy of the sample), 10 cycles.

Expected (seed 003 §3-4, Figs. 6-8, 13, 15):
* hysteresis loops: loading and unloading follow different paths, so every
  cycle's loop in the q - eps1 plane encloses an area (here: at least 5 % of its
  bounding box, q range x resilient strain; an elastic response would give ~0);
* the plastic axial strain accumulates at a decreasing rate ("a relatively large
  plastic strain is accumulated in the first loading but the increment reduces
  to zero as the cyclic loading continues"), and eq. 8,
  eps_p = alpha N^beta / (1 + gamma N^beta), fits it with R^2 > 0.95 (seed 003:
  R^2 = 0.9997 for 50 cycles of 12596 crushable spheres);
* the resilient modulus is insensitive to the number of cycles (seed 003 §4:
  "the resilient modulus is insensitive to the number of cycles"): within
  +-15 % of its mean over cycles 2-10;
* the programme is the stress-controlled one asked for: q reaches q_max at each
  peak and q_min at each end within 3 % of sigma1 (the top platen is servoed within 0.5 %; q also
  carries the bottom platen and the lateral wall).

Run with -s to see the measured values.
"""
import json

import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

P, S_L, U_A, CYCLES = 200e3, 0.5, 1.0, 10


@pytest.fixture(scope="module")
def cyclic_run(tmp_path_factory):
    from tidem.generate import Uniform, prep
    from tidem.lab.cyclic import Cyclic

    material = {"name": "sand", "density": 2650.0, "kn": 2e6, "ks": 2e6, "friction": 0.5}
    sample = prep.random_cylinder_sample(Uniform(1.6e-3, 2.4e-3), (0.0, 0.0, 0.0), 0.0145, 0.034,
                                         0.40, np.random.default_rng(3), material,
                                         method="contraction")
    prep.prepare(sample, P, porosity=0.40, method="contraction", recipe="dense")
    out = tmp_path_factory.mktemp("cyclic")
    # the reference at an inertial number of about 2e-3: a peak to set S_L, quickly
    test = Cyclic(sample, pressure=P, stress_level=S_L, amplitude=U_A, cycles=CYCLES,
                  reference_strain_rate=4.0, history_every=100)
    history = test.run(out)
    result = {"test": test, "history": history, "summary": test.summary(), "out": out,
              "n": sample.world.n}
    sample.world.destroy()
    return result


def test_programme_follows_seed_003(cyclic_run):
    s, h = cyclic_run["summary"], cyclic_run["history"]
    axial, _ = cyclic_run["test"].cycle_table()
    sigma1_max = P + s["q_max"]
    report("cyclic programme", n=cyclic_run["n"], q_peak=s["q_peak"], q_max=s["q_max"],
           q_min=s["q_min"], q_at_peaks_max_err=float(np.max(np.abs(axial.q_max - s["q_max"]))),
           q_at_ends_max_err=float(np.max(np.abs(axial.q_min - s["q_min"]))))
    assert s["q_max"] == pytest.approx(S_L * s["q_peak"]) and s["q_min"] == pytest.approx(0.0)
    assert not s["failed"] and s["cycles_completed"] == CYCLES
    cycle = h["cycle"]
    assert np.all(np.diff(cycle) >= 0) and cycle[0] == 0 and cycle.max() == CYCLES
    assert np.all(np.abs(axial.q_max - s["q_max"]) < 0.03 * sigma1_max)
    assert np.all(np.abs(axial.q_min - s["q_min"]) < 0.03 * sigma1_max)


def test_hysteresis_loops(cyclic_run):
    s = cyclic_run["summary"]
    area = np.array(s["loop_area"])
    box = (s["q_max"] - s["q_min"]) * np.array(s["resilient"])
    report("cyclic loops", loop_area=str(np.round(area, 2).tolist()),
           area_over_box=str(np.round(area / box, 3).tolist()))
    assert np.all(area > 0.05 * box)


def test_plastic_strain_accumulates_at_a_decreasing_rate(cyclic_run):
    s = cyclic_run["summary"]
    inc = np.array(s["plastic"])
    fit = s["eq8"]
    report("cyclic plastic strain", plastic=str(np.round(inc, 7).tolist()),
           accumulated=s["plastic_accumulated"][-1], alpha=fit["alpha"], beta=fit["beta"],
           gamma=fit["gamma"], r2=fit["r2"])
    assert s["plastic_accumulated"][-1] > s["plastic_accumulated"][0] > 0
    assert inc[0] > inc[1] > 0
    assert inc[1:4].mean() > inc[-3:].mean() > 0
    assert fit["r2"] > 0.95


def test_resilient_modulus_is_insensitive_to_cycles(cyclic_run):
    s = cyclic_run["summary"]
    e_ur = np.array(s["resilient_modulus"][1:])
    report("cyclic resilient modulus", E_ur=s["E_ur"],
           spread=(e_ur.max() - e_ur.min()) / e_ur.mean())
    assert np.all(np.abs(e_ur / e_ur.mean() - 1.0) < 0.15)


def test_outputs(cyclic_run):
    from tidem.io import read_history

    out = cyclic_run["out"]
    h = read_history(out / "history.csv")
    for col in ("cycle", "q_target", "eps1", "eps_v", "q", "sigma3", "CN_eff", "porosity_eff"):
        assert col in h
    for name in ("hysteresis.png", "plastic_strain.png", "reference/triaxial.png"):
        assert (out / name).stat().st_size > 0
    info = json.loads((out / "summary.json").read_text())
    assert [p["name"] for p in info["phases"]] == ["consolidate", "cyclic"]
    assert info["eq8"]["r2"] == pytest.approx(cyclic_run["summary"]["eq8"]["r2"])
