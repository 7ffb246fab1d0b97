# Gap diagnosis of biaxial curves (2D) with an effect the diagnosis is not told about:
# withheld-effect data made by tidem (tidem.gap.withheld: the closed-form effect model
# with rolling resistance mu_r = 0.3 and a 1 % scatter) at 50, 100, 200 and 400 kPa.
# The base model (kn, ks/kn, mu) is calibrated on 50-200 kPa, the 400 kPa curve is held
# out, and each catalogued effect is scored by the held-out gap it leaves.  Seconds on
# one core.  `--smoke`: two effects, fewer load steps.
name: gap_biaxial_2d
data:
  withheld: {effect: rolling_resistance, strength: 0.3, noise: 0.01, seed: 1}
holdout: {pressures: [400.0e3]}
simulator: closed_form
parameters:
  kn: {initial: 3.5e7, lower: 1.0e7, upper: 2.0e8}
  ks_kn: {initial: 0.65, lower: 0.05, upper: 1.0}
  mu: {initial: 0.35, lower: 0.05, upper: 1.5}
effects: [rolling_resistance, breakage, upscaling]
diagnosis: {load_steps: 20, targets: [q, eps_v], threshold_factor: 3.0}
smoke:
  effects: [rolling_resistance, upscaling]
  diagnosis.load_steps: 10
