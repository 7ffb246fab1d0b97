# Calibration of kn, ks/kn and mu of a biaxial test (2D disks) against the
# curves in biaxial_2d_synthetic.csv: q and eps_v against eps1 at 100 and
# 200 kPa, made by tidem itself with kn = 5e7 N/m, ks/kn = 0.5, mu = 0.5 on
# this very lab case (SOURCE.md), so the answer is known.  The start is 30 %
# off on every parameter.  The improved method (central composite design with
# cross terms inside the bounds, then Levenberg-Marquardt on the simulator)
# runs on a local process pool; `--set method.type=seed000` runs seed 000's
# one-factor design with BFGS instead.
#
# About 200 disks per test; each design point is two biaxial tests (5-10 s on
# one core to 1 % strain, on the one specimen of preparation: fixed).  `tidem calibrate calibrate_biaxial_2d --smoke --out DIR` runs one
# seed 000 pass on the 100 kPa curve up to 0.5 % strain with a smaller sample:
# it checks the whole chain (data, design, simulations, material.yaml,
# report.md) rather than giving a good answer.
name: calibrate_biaxial_2d
data:
  file: biaxial_2d_synthetic.csv      # relative to this file
  units: {stress: kPa, strain: percent}
  load_steps: 10
  targets: [q, eps_v]
lab:
  name: calibrate_biaxial_2d_lab
  dim: 2
  seed: 1
  arch: cpu
  engine: {local_damping: 0.7}
  materials:
    # The specimen is made and consolidated with these (the start below), once
    # per pressure: every point re-equilibrates that one specimen with its own
    # kn, ks and mu (preparation: fixed).
    - {name: sand, density: 2650, kn: 3.5e7, ks: 2.275e7, friction: 0.35}
  specimen:
    shape: box
    size: [0.02, 0.04]
    psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}
    porosity: 0.2
    method: expansion
    recipe: dense
  test:
    type: biaxial
    sigma3: [100.0e3, 200.0e3]
    strain_rate: auto
    inertial_number: 2.0e-3
    max_strain: 0.02
    membrane: 0.05
    ramp_steps: 100
    # The lateral lines must outrun the dilation: the servo's default cap is the
    # speed of inertial number 1e-3, here one axial strain rate in total, so the
    # sample could not dilate and sigma3 rose 15 % by 2 % strain.  0.3 m/s lets
    # them move at 5x (100 kPa) and 3.5x (200 kPa) the axial rate.
    servo_cap: 0.3
  output: {history_every: 50, snapshots: false, plots: false}
parameters:
  kn: {initial: 3.5e7, lower: 1.0e7, upper: 2.0e8}      # truth 5e7 (-30 %)
  ks_kn: {initial: 0.65, lower: 0.1, upper: 1.0}        # truth 0.5 (+30 %)
  mu: {initial: 0.35, lower: 0.05, upper: 1.5}          # truth 0.5 (-30 %)
# One specimen for every point: consolidating anew with each point's materials
# rearranges the grains chaotically (a 1e-3 change of kn moves them by 0.02-0.04
# radii) and makes the curves a new draw per point (docs/calibration.md).
preparation: fixed
method:
  type: improved
  # On one specimen a change of 1e-3 to 1e-2 of any parameter still moves q by
  # 0.3-0.9 % of its peak (the floor, docs/calibration.md "One specimen"), as
  # much as a 2 % step of ks/kn: designs and finite differences of 10 % see the
  # trend, narrower ones would fit the floor.
  min_delta: 0.1
  fd_step: 0.1
  # The surfaces settle in the ks/kn-mu valley (ks/kn 0.83, mu 0.46); the
  # refinement, its residuals and Jacobian fitted to every point within 1.5
  # fd_step (jacobian_radius), walks down it in 8 steps: 96 simulations,
  # every parameter within 3.4 % (docs/calibration.md "One specimen").
  refine_iterations: 8
executor:
  type: local
  workers: 2
smoke:
  lab.specimen.size: [0.012, 0.024]
  lab.test.sigma3: [100.0e3]
  data.pressures: [100.0e3]
  data.max_strain: 0.005
  data.load_steps: 5
  method.type: seed000
  method.iterations: 1
  replicates: 1
  # in this process: a pool's workers would each start Taichi and make the sample
  # again, which costs more than the eight short points they share
  executor.type: serial
