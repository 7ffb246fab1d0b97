"""Lab contrasts: the whole chain (sample preparation, servo, biaxial test, fits)
reproduces two qualitative results of the literature on small 2D samples.

1. Rolling resistance raises strength.  The same dense sample (rolling-resistance
   linear law, seed 003 §2.1 eq. 2; mu_r = 0 while it is prepared, as seed 003 §2.3:
   "The rolling resistance coefficient is set to zero during the specimen
   preparation") sheared in biaxial compression at mu_r = 0, 0.1 and 0.4: the
   peak friction angle, sin(phi) = (s1 - s3) / (s1 + s3), rises with mu_r
   (Iwashita & Oda 1998, J. Eng. Mech. 124(3): rolling resistance at the contacts
   raises the peak strength of disk assemblies; seed 003 §2.1 cites it).  Expected:
   strictly increasing, each step by more than MARGIN_DEG.  Measured (338 disks,
   this set-up): the steps are 4.6 to 5.4 degrees (0 -> 0.1) and 6.4 to 8.5
   degrees (0.1 -> 0.4) over four samples (rng seeds 1-4); the same sample
   sheared 20 % slower or faster moves its peak by at most 0.35 degrees.  (The
   absolute peaks of different samples spread over up to 8 degrees: hence one
   sample, restored, for every mu_r.)  The test reruns mu_r = 0 at 0.8 times the
   strain rate and checks that this run-to-run change stays below a quarter of
   the margin.

2. Bonding gives a residual strain after unloading (seed 001 §4.3.2 and
   conclusions 2, 4: a parallel-bonded specimen unloaded after its peak keeps a
   large residual strain; below its strength it returns along its loading line).
   Parallel bonds (Potyondy & Cundall 2004) are installed after consolidation;
   the sample is loaded past its peak (bonds breaking, strain softening) and
   unloaded to the confining stress (q = 0: platens reversed, then all four
   walls servoed to sigma3): it keeps a residual axial strain.  The same sample
   loaded to 80 % of the deviator at which its first bond broke and unloaded
   returns to near zero strain with every bond intact.  Expected: broken bonds
   > 0 versus == 0, residual after the peak more than 10 times the sub-critical
   one, and the sub-critical residual below 2 % of the strain it reached.

Run with -s to see the measured values.
"""
import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

RADII = (1.0e-3, 1.5e-3)       # m, uniform radii
BOX = (0.04, 0.06)             # m: 338 disks at the densities reached
SIGMA3 = 1.0e5                 # Pa
RATE = 1.0                     # 1/s: inertial number I < 1e-3 (seed 003 §2.3)
# critical_timestep() bounds the spin with ks r^2 plus the rolling (or bond) spring,
# twice the stiffest a disk meets; 0.4 of it stays well inside the centred-difference
# limit and halves the steps
DT_SAFETY = 0.4

MU_RS = (0.0, 0.1, 0.4)        # PFC's rolling resistance coefficient
MARGIN_DEG = 2.0
NOISE_RATE = 0.8               # the rerun's strain rate, relative

BOND_KN_RATIO = 3.0            # bond normal stiffness kn_b A over the contact kn
BOND_STRENGTH = 1.0e6          # Pa, tensile strength = cohesion
SUB_CRITICAL = 0.8             # of the deviator at the first bond breakage


def _sample(material: dict, contact: str = "linear"):
    from tidem.generate import Uniform, prep

    s = prep.random_box_sample(Uniform(*RADII), (0.0, 0.0), BOX, 0.30, np.random.default_rng(1),
                               material, contact=contact, dt_safety=DT_SAFETY)
    prep.prepare(s, SIGMA3, recipe="dense")
    return s


# ---------------------------------------------------------------------- rolling resistance
def _peak_angle(sample, saved, mu_r: float, rate: float) -> dict:
    from tidem.calibrate.fits import friction_angles
    from tidem.lab import Biaxial

    sample.restore(saved)
    sample.world.set_material(sample.material, rolling_friction=mu_r)
    test = Biaxial(sample, sigma3=SIGMA3, strain_rate=rate, max_strain=0.08,
                   post_peak_strain=0.01, consolidate=False, ramp_steps=500)
    h = test.run()
    fit = friction_angles(h["sigma1"], h["sigma3"])
    peak = int(fit.params["peak_index"])
    return {"phi": fit.params["phi_peak_deg"], "eps1_peak": h["eps1"][peak],
            "I_max": float(h["I"].max()), "servo": test.summary()["sigma3_deviation_mean_to_peak"]}


@pytest.fixture(scope="module")
def rolling_runs():
    material = {"name": "sand", "density": 2650.0, "kn": 1.0e7, "friction": 0.5,
                "rolling_friction": 0.0}
    sample = _sample(material, contact="rolling")      # prepared with mu_r = 0
    saved = sample.save()
    runs = {mu_r: _peak_angle(sample, saved, mu_r, RATE) for mu_r in MU_RS}
    runs["rerun"] = _peak_angle(sample, saved, MU_RS[0], NOISE_RATE * RATE)
    runs["n"] = sample.world.n
    sample.world.destroy()
    return runs


def test_rolling_resistance_raises_the_peak_friction_angle(rolling_runs):
    phi = [rolling_runs[mu_r]["phi"] for mu_r in MU_RS]
    for mu_r in MU_RS:
        r = rolling_runs[mu_r]
        report(f"lab contrast rolling mu_r={mu_r}", n=rolling_runs["n"], phi_peak=r["phi"],
               eps1_at_peak=r["eps1_peak"], I_max=r["I_max"], sigma3_dev=r["servo"])
        assert r["servo"] < 0.02          # sigma3 held (mean error to the peak)
    steps = np.diff(phi)
    report("lab contrast rolling steps", step_0_to_mid=steps[0], step_mid_to_high=steps[1],
           margin=MARGIN_DEG)
    assert np.all(steps > MARGIN_DEG)


def test_peak_angle_noise_is_below_the_margin(rolling_runs):
    ref, rerun = rolling_runs[MU_RS[0]]["phi"], rolling_runs["rerun"]["phi"]
    report("lab contrast rolling noise", phi=ref, phi_slower=rerun, change=rerun - ref)
    assert abs(rerun - ref) < 0.25 * MARGIN_DEG


# ---------------------------------------------------------------------- bonds
def _biaxial_unload():
    """A Biaxial test followed by unloading to q = 0 (the platens reversed at the
    loading rate, seed 001 §4.3) and a hold with all four walls servoed to sigma3;
    ``load_to_q`` ends the loading at that deviator instead."""
    from tidem.lab import Biaxial
    from tidem.lab.protocol import Phase, consolidation_phase

    class BiaxialUnload(Biaxial):
        def __init__(self, sample, sigma3, strain_rate, load_to_q=None, **options):
            super().__init__(sample, sigma3, strain_rate, consolidate=False, **options)
            self.load_to_q = load_to_q

        def phases(self):
            (shear,) = super().phases()
            if self.load_to_q is not None:
                ends = shear.done       # still called first: it tracks the peak
                shear.done = lambda t: ends(t) or self.deviator() >= self.load_to_q
            unload = Phase("unload", enter=self._reverse_platens,
                           done=lambda t: self.deviator() <= 0.0, max_steps=200_000)
            return [shear, unload, consolidation_phase(self.sigma3, name="hold")]

        def deviator(self) -> float:
            f, a = self.servo.forces(), self.specimen.areas()
            return self.servo.stress(self.platens, f, a) - self.servo.stress(self.laterals, f, a)

        def _reverse_platens(self, test):
            speed = 0.5 * self.strain_rate * self.specimen.axial_length(self.lengths0)
            for k in self.platens:
                self.servo.release(k, velocity=-speed * self.specimen.direction(k))

    return BiaxialUnload


def _load_unload(sample, saved, **ends) -> dict:
    sample.restore(saved)
    w = sample.world
    test = _biaxial_unload()(sample, SIGMA3, RATE, history_every=100, **ends)
    h = test.run()
    loading = h["phase"] == 0
    broken = w.broken_bonds()
    first = broken["time"][0] if len(broken["time"]) else np.inf
    return {"eps1_res": float(h["eps1"][-1]), "eps1_max": float(h["eps1"].max()),
            "q_peak": float(h["q"][loading].max()), "q_end_loading": float(h["q"][loading][-1]),
            "q_first_break": float(h["q"][loading & (h["time"] <= first)].max()),
            "q_end": float(h["q"][-1]), "sigma3_end": float(h["sigma3"][-1]),
            "counts": w.bond_counts()}


@pytest.fixture(scope="module")
def bonded_runs():
    material = {"name": "rock", "density": 2650.0, "kn": 1.0e8, "friction": 0.5}
    sample = _sample(material)
    w = sample.world
    # every contact and near-contact bonded, unloaded, at the consolidated state;
    # kn_b per unit area so that kn_b A = BOND_KN_RATIO kn at the mean radius (2D: A = 2R)
    installed = w.add_bonds(gap=0.1 * float(w.radii.min()), model="parallel",
                            radius_multiplier=1.0,
                            kn=BOND_KN_RATIO * material["kn"] / (2.0 * float(w.radii.mean())),
                            tensile_strength=BOND_STRENGTH, cohesion=BOND_STRENGTH,
                            friction_angle=0.0)
    sample.servo.update_particles()
    saved = sample.save()
    post = _load_unload(sample, saved, post_peak_strain=0.005, max_strain=0.05)
    sub = _load_unload(sample, saved, load_to_q=SUB_CRITICAL * post["q_first_break"],
                       max_strain=0.05)
    w.destroy()
    return {"post_peak": post, "sub_critical": sub, "installed": installed}


def test_bonded_sample_unloaded_to_sigma3(bonded_runs):
    for case in ("post_peak", "sub_critical"):
        r = bonded_runs[case]
        assert abs(r["q_end"]) < 0.01 * SIGMA3, case
        assert abs(r["sigma3_end"] / SIGMA3 - 1) < 0.005, case


def test_post_peak_unloading_leaves_a_residual_strain(bonded_runs):
    post, sub = bonded_runs["post_peak"], bonded_runs["sub_critical"]
    for case, r in (("post_peak", post), ("sub_critical", sub)):
        report(f"lab contrast bonds {case}", installed=bonded_runs["installed"],
               q_peak=r["q_peak"], q_first_break=r["q_first_break"], eps1_max=r["eps1_max"],
               eps1_residual=r["eps1_res"], **r["counts"])
    c = post["counts"]
    assert c["tension"] + c["shear"] > 0
    assert post["q_end_loading"] < 0.9 * post["q_peak"]      # loaded past the peak
    assert post["eps1_res"] > 10.0 * abs(sub["eps1_res"])


def test_sub_critical_unloading_is_elastic(bonded_runs):
    sub = bonded_runs["sub_critical"]
    assert sub["counts"]["intact"] == sub["counts"]["total"] == bonded_runs["installed"]
    assert abs(sub["eps1_res"]) < 0.02 * sub["eps1_max"]
