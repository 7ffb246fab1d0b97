# Marsal calibration of crushable clusters (seed 004 §2): stones of 2.5, 5 and 10 cm
# (Marsal's sizes), each a cluster of 12 disks held by parallel bonds, crushed one by
# one between two rigid platens closing at constant speed.  The crushing load is the
# peak before the first drop of 30 %.  The bond strength sigma_c = sigma_ref
# (d / 5 cm)^beta is calibrated so that the loads follow P = eta d^lambda with
# lambda = 1.3 (Marsal: 1.2 to 1.8): starting from beta = lambda - 2 (a disk is taken
# as a slab as thick as the stone, so a load is a stress times d^2), rounds of
# crushing correct beta and sigma_ref until lambda is within 0.02 and eta within 5 %.
# Writes calibrated_material.yaml with the bond law, marsal.png (loads against size,
# fit and target), force_displacement.png and fragments.png.  About a minute on a laptop;
# `tidem run crushing_cluster_2d --smoke --out DIR` runs a smaller version.
# The other end of Marsal's range: --set test.marsal.exponent=1.7 --set test.marsal.eta=1.6e6
# Statistics over shapes and orientations: --set test.per_size=8 --set test.cluster.templates=4
#   --set test.cluster.rotate=true
name: crushing_cluster_2d
dim: 2
seed: 3
engine:
  local_damping: 0.7
materials:
  - name: rock
    density: 2650
    kn: 1.0e9                 # N/m per metre of thickness (2D)
    friction: 0.5
test:
  type: crushing
  sizes: [0.025, 0.05, 0.1]
  per_size: 1
  cluster: {kind: polygon, elements: 12, jitter: 0.1}
  bond:
    modulus: 1.0e9            # Pa: bond kn A = E_b for touching equal disks (2D)
    tensile_strength: 1.3e6   # Pa: first guess of sigma_ref at d_ref
    d_ref: 0.05
  marsal: {eta: 5.0e5, exponent: 1.3}   # P = 10 kN at d = 5 cm
  speed_ratio: 2.0e-4
  drop: 0.3
  after_crush: 0.05          # then 5 % more closure, to see the fragments
output:
  plots: true
smoke:                        # --smoke: two rounds of calibration at most, no extra closure
  test.marsal.max_rounds: 2
  test.marsal.tol_eta: 0.15
  test.marsal.tol_exponent: 0.1
  test.after_crush: 0.0
