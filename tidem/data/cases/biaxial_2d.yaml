# Biaxial compression of about 1300 disks (2D, unit thickness) at three confining
# pressures: a 5 cm x 10 cm box of four lines, the side lines servo-controlled to
# sigma3 (seed 001 eq. 9-14), the platens strain-controlled at the rate of an
# inertial number of 1e-3 (seed 003 §2.3), to 10 % axial strain.  The side lines
# are a soft membrane (5 % of the platens' contact stiffness, as seed 003's
# cylinder): the servo's lag is proportional to the wall stiffness (eq. 14), and
# rigid side lines lag by about 5 % of sigma3 at this rate.  The sample is
# densified by radius expansion without friction (dense recipe) and consolidated
# to each pressure before its test; the curves are plotted together with the
# Mohr circles and the envelope of their peaks.  A few minutes on a laptop;
# `tidem run biaxial_2d --smoke --out DIR` runs a small version in seconds.
#
# Paper sizes: seed 001's biaxial samples hold some 10,000 disks; set
# specimen.size to [0.1, 0.2] (about 5,000 disks here) or shrink the PSD, and
# test.inertial_number to 1e-4 for a strictly quasi-static curve (10 times longer).
name: biaxial_2d
dim: 2
seed: 1
engine:
  local_damping: 0.7          # PFC-style damping for quasi-static loading
materials:
  - name: sand
    density: 2650             # kg/m^3 (quartz)
    kn: 5.0e7                 # N/m per metre of thickness: kn / (sigma3 d) = 250 at 100 kPa
    friction: 0.5
specimen:
  shape: box
  size: [0.05, 0.1]           # width x height [m]; y is the axial direction
  psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}
  porosity: 0.2               # densified to this, then consolidated
  method: expansion
  recipe: dense
test:
  type: biaxial
  sigma3: [100.0e3, 200.0e3, 400.0e3]
  strain_rate: auto           # the rate of test.inertial_number at sigma3
  inertial_number: 1.0e-3
  max_strain: 0.1
  membrane: 0.05              # side line stiffness / platen stiffness
  ramp_steps: 500             # the platens reach their speed over 500 steps (no impulsive start)
output:
  history_every: 500
  snapshot_every: 0           # snapshots at the end of each phase
smoke:                        # --smoke: about 200 disks, two pressures, 1 % strain (seconds)
  specimen.size: [0.02, 0.04]
  test.sigma3: [100.0e3, 200.0e3]
  test.inertial_number: 2.0e-3
  test.max_strain: 0.01
  test.ramp_steps: 100
  output.history_every: 50
