# A rockfill slope as in seed 004 §3.3: half a fill, 12 m high, with a 62 deg face
# (the paper studies 60 to 66 deg).  About 4,000 disks of 0.2-0.3 m with rolling
# resistance (their round shape alone cannot hold a steep face) are compacted by
# radius expansion to a porosity of 0.18 in a 20 m x 12.5 m box of lines on a row of
# fixed base disks, settled under gravity, cut to the slope (a retaining line holds
# the face while it settles), then the line is removed and the fill is cycled until
# the criteria of seed 004 §3.2-3.3 give a verdict: stable, unstable or failed.
# Writes history.csv (every criterion), fill_unbalanced.png (seed 004 Fig. 5),
# momentum_ratio.png (Fig. 6), displacement.png and summary.json.
#
# The material: the keys below, or `material_file: material.yaml` written by
# `tidem calibrate` (then delete the material: section).  The factor of safety by
# strength reduction: --set strength_reduction.enabled=true (many more steps); by
# default in bulk terms (tan(phi)/F through phi(mu), measured first by biaxial tests
# of the fill's material at its porosity: docs/slope.md), mode: contact divides mu.
# `tidem run slope_2d --smoke --out DIR` runs a 0.8 m x 0.4 m version in a minute.
name: slope_2d
dim: 2
seed: 4
material:
  name: rockfill
  density: 2650              # kg/m^3
  kn: 6.0e7                  # N/m per metre: kn / (sigma d) ~ 1000 at the base (240 kPa)
  friction: 0.8
  rolling_friction: 0.3      # mu_r: |M| <= mu_r R Fn (seed 003 eq. 2)
  damping_ratio: 0.3
  contact: rolling
fill:
  width: 20.0
  height: 12.5
  psd: {type: uniform, rmin: 0.10, rmax: 0.15}
  porosity: 0.18
  base: particles
  runout: 12.0               # base beyond the toe: room for debris
  settle_steps: 20000
slope:
  height: 12.0
  angle: 62.0
criteria:
  window_steps: 20000        # seed 004: 50,000 cycles of PFC2D
judge:
  max_steps: 80000
  check_every: 1000
strength_reduction:
  enabled: false
  step: 0.1
  max_factor: 3.0
  trial_steps: 20000
smoke:                       # --smoke: about 300 disks, the 0.8 m x 0.4 m version (a minute)
  material.kn: 1.0e6
  fill.width: 0.8
  fill.height: 0.4
  fill.psd: {type: uniform, rmin: 0.012, rmax: 0.018}
  fill.runout: 0.4
  fill.settle_steps: 2000
  fill.relax_steps: 100
  slope.height: 0.35
  criteria.window_steps: 2000
  judge.max_steps: 8000
  judge.check_every: 500
  strength_reduction.trial_steps: 5000
  strength_reduction.step: 0.5
  strength_reduction.refine: 0
