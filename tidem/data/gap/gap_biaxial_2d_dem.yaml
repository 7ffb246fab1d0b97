# Gap diagnosis on DEM: biaxial curves (2D disks) made by DEM with an effect the diagnosis
# is not told about (tidem/data/gap/dem/, SOURCE.md there; made by
# scripts/make_withheld_data.py --simulator dem), diagnosed with the DEM itself.
# The lab is a 36 mm x 72 mm box of about 650 disks (radii 0.8-1.2 mm) to 2 % axial
# strain at 100, 200 and 400 kPa: nine times the grains of calibrate_biaxial_2d's smoke
# sample, for a third of its sample-to-sample scatter at about twice the cost per run
# (a run of so few grains costs mostly kernel launches).  The base (kn, ks/kn, mu)
# starts 10 % off the parameters the data were made with, standing for a prior
# calibration: the screen (diagnosis.fitter: screen, tidem.gap.screen) linearises the
# DEM about that start.  The data were made on another sample (lab seed 7) than the
# diagnosis shears (seed 1).  The noise floor N comes from three more samples (seeds
# 2-4): each one's curves at the start taken as data, the base calibrated on them by
# the same screen, and the held-out RMS it leaves measured (diagnosis.null_gap): the
# gap calibration leaves where no effect is missing.  Three samples give it roughly,
# so the gap counts as closed below 1.5 N (threshold_factor 1.5; the default 3 is for
# the data's own scatter, not a model's).
# 100 kPa is held out (200 and 400 kPa calibrate): on this split the no-effect, both
# rolling-resistance and the uncatalogued datasets of the DEM suite get what issue 7
# asks; breakage, which acts most at 400 kPa, is found at its larger strength when
# 400 kPa is held out as well, and no single held-out pressure suits every effect; holding out each pressure in
# turn (holdout.pressures: each) gets fewer (docs/gap.md, "Other splits").  Each
# effect's dose is searched on the DEM itself: the three best of the interpolated
# optimum and the scan doses are simulated, the best fit of the calibration curves kept
# (diagnosis.search); the scan doses suit this box (grains up to 3.5 times larger;
# none of them a strength the suite plants).
# Tens of minutes on one core; a rerun from the point cache, seconds.
name: gap_biaxial_2d_dem
data:
  file: dem/withheld_a.csv
  units: {stress: kPa, strain: percent}
holdout: {pressures: [100.0e3]}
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
    size: [0.036, 0.072]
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
            trust: 0.3, refine: false, search: 3, seeds: [2, 3, 4],
            scan: {breakage: [0.03, 0.06, 0.1, 0.15], upscaling: [1.5, 2.5, 3.5]}}
smoke:
  effects: [rolling_resistance]
  diagnosis.seeds: []
  lab.specimen.size: [0.012, 0.024]
