# Gap diagnosis on DEM: biaxial curves (2D disks) made by DEM with an effect the diagnosis
# is not told about (tidem/data/gap/dem/, SOURCE.md there; made by
# scripts/make_withheld_data.py --simulator dem), diagnosed with the DEM itself.
# The lab is the smoke sample of calibrate_biaxial_2d (about 70 disks, 12 mm x 24 mm) to
# 2 % axial strain at 100, 200 and 400 kPa; the base (kn, ks/kn, mu) starts 10 % off the
# parameters the data were made with, standing for a prior calibration: the screen
# (diagnosis.fitter: screen, tidem.gap.screen) linearises the DEM about that start.
# The data were made on another sample (lab seed 7) than the diagnosis shears (seed 1).
# The noise floor N comes from two more samples (seeds 2, 3): each one's curves at the
# start taken as data, the base calibrated on them by the same screen, and the held-out
# RMS it leaves measured (diagnosis.null_gap): the gap calibration leaves where no effect
# is missing.  Two samples give it roughly (their own held-out scatter alone, 0.07-0.13
# between pairs at 400 kPa, varies by 30 %), so the gap counts as closed below 1.5 N
# (threshold_factor 1.5; the default 3 is for the data's own scatter, not a model's).
# 400 kPa is held out (100 and 200 kPa calibrate): there the 72-disk sample's scatter is
# smallest (0.07-0.13 of the scaled curves, against 0.1-0.5 at 100 kPa), breakage acts
# most, and a pressure law outside the catalogue shows (at a middle pressure a fit on the
# two others interpolates it).  Each effect's dose is searched on the DEM itself: the
# three best of the interpolated optimum and the scan doses are simulated, the best fit
# of the calibration curves kept (diagnosis.search).  Tens of minutes on one core; a
# rerun from the point cache, seconds.
name: gap_biaxial_2d_dem
data:
  file: dem/withheld_a.csv
  units: {stress: kPa, strain: percent}
holdout: {pressures: [400.0e3]}
simulator: dem
lab:
  name: gap_biaxial_2d_dem_lab
  dim: 2
  seed: 1
  arch: cpu
  engine: {local_damping: 0.7}
  materials:
    - {name: sand, density: 2650, kn: 5.0e7, friction: 0.5}
  specimen:
    shape: box
    size: [0.012, 0.024]
    psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}
    porosity: 0.2
    method: expansion
    recipe: dense
  test:
    type: biaxial
    sigma3: [100.0e3, 200.0e3, 400.0e3]
    strain_rate: auto
    inertial_number: 2.0e-3
    max_strain: 0.0205
    membrane: 0.05
    ramp_steps: 100
    servo_cap: 0.3
  output: {history_every: 50, snapshots: false, plots: false}
parameters:
  kn: {initial: 4.5e7, lower: 1.0e7, upper: 2.0e8}
  ks_kn: {initial: 0.55, lower: 0.1, upper: 1.0}
  mu: {initial: 0.45, lower: 0.05, upper: 1.5}
effects: [rolling_resistance, breakage, upscaling]
diagnosis: {load_steps: 10, targets: [q, eps_v], threshold_factor: 1.5, fitter: screen, fd_step: 0.1,
            trust: 0.3, refine: false, search: 3, seeds: [2, 3]}
smoke:
  effects: [rolling_resistance]
  diagnosis.seeds: []
