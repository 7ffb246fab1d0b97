# Seismic shaking of a rockfill dyke as in seed 004 §4: an embankment 18 m long and
# 5 m high with 50 deg faces on one row of fixed disks (the hard rock), shaken from
# that row by five cycles of a harmonic base acceleration of PGA 0.2 g at 3, 1 and
# 0.3 Hz.  About 3,000 disks of 0.12-0.18 m with rolling resistance are compacted in
# an 18 m x 5.2 m box, settled, cut to the dyke, released and judged (the static
# verdict of the slope case); the yield acceleration is measured by tilting gravity
# (pseudo-static) for the Newmark estimate; each frequency then shakes the same
# settled dyke.  Lateral boundaries: free field (the dyke stands free on a base row
# that runs 5 m beyond each toe).  Writes per frequency <f>Hz/monitors.csv (crest,
# mid-slope, toe, base) and <f>Hz/displacement.png, and max_acceleration.png,
# max_displacement.png (seed 004 Fig. 11-12), acceleration_profile.png, summary.json.
#
# The material: the keys below, or `material_file: material.yaml` from
# `tidem calibrate`.  The full size takes a while (scripts/dyke_full.py records the
# wall time of each frequency); `tidem run dyke_shaking_2d --smoke --out DIR` runs a
# 1.2 m x 0.3 m dyke with one cycle of each frequency in about 40 s of one core.
# Checkpoints (checkpoints/): the settled dyke, every shaking.checkpoint_every steps
# and each finished frequency; `tidem run ... --resume` continues from the newest.
name: dyke_shaking_2d
dim: 2
seed: 5
material:
  name: rockfill
  density: 2650
  kn: 1.5e7                  # N/m per metre: kn / (sigma d) ~ 1000 at the base
  friction: 0.8
  rolling_friction: 0.9        # seed 003 Table 1 (rockfill); at 0.5 the full-size 50 deg
                              # faces slide at rest (the dyke does not stand)
  damping_ratio: 0.3
  contact: rolling
fill:
  width: 18.0
  height: 5.2
  psd: {type: uniform, rmin: 0.06, rmax: 0.09}
  porosity: 0.18
  runout: 5.0
  back_runout: 5.0
  settle_steps: 10000
dyke:
  length: 18.0
  height: 5.0
  angle: 50.0
criteria:
  window_steps: 10000
judge:
  max_steps: 40000
  check_every: 1000
shaking:
  signal: {type: harmonic, pga_g: 0.2, cycles: 5}
  frequencies: [3.0, 1.0, 0.3]
  damping: 0.05              # local damping while shaking (0.7 would damp the waves)
  a_yield_g: measured
  yield_step: 0.05
  yield_trial_steps: 10000
smoke:                       # --smoke: about 300 disks, one cycle of each frequency
  material.kn: 2.0e5
  fill.width: 1.2
  fill.height: 0.32
  fill.psd: {type: uniform, rmin: 0.012, rmax: 0.018}
  fill.runout: 0.3
  fill.back_runout: 0.3
  # twice the default step (0.4 of sqrt(m/kn), PFC's usual margin): the one cycle at
  # 0.3 Hz is 8,600 steps instead of 17,000; the peaks differ from those at 0.2 by
  # 2-13 %, the permanent displacements by 10-18 % (docs/seismic.md); the step
  # counts below are halved with it (the same simulated times)
  fill.dt_safety: 0.4
  fill.settle_steps: 1000
  fill.relax_steps: 50
  dyke.length: 1.2
  dyke.height: 0.3
  criteria.window_steps: 1000
  judge.max_steps: 2000
  judge.check_every: 250
  shaking.signal.cycles: 1
  shaking.a_yield_g: 0.1
  shaking.layers: 4
