# Biaxial compression of about 800 elongated grains (2D, unit thickness): rigid
# clumps of two overlapping disks, length / width 1.8 (tidem.generate.clumps.elongated),
# in a 4 cm x 8 cm box of four lines, the side lines servo-controlled to sigma3
# (seed 001 eq. 9-14), the platens strain-controlled at the rate of an inertial
# number of 5e-4 (seed 003 §2.3), to 10 % axial strain.  The material is
# biaxial_2d's; `--set specimen.grains=null` runs the same case on disks (the
# same PSD of equivalent radii, seed, preparation, pressures and rate), which is
# how docs/lab/biaxial.md ("Elongated grains") compares the shapes: elongated
# grains interlock and reach a higher peak friction angle than disks.
# The clumps are placed at random orientations in an enlarged box and densified
# frictionless by contraction (a clump cannot grow: method contraction), then
# consolidated to each pressure.  A few minutes on a laptop;
# `tidem run biaxial_clumps_2d --smoke --out DIR` runs a small version in seconds.
#
# Paper sizes: set specimen.size to [0.1, 0.2] (about 5,000 clumps of 10,000 pebbles)
# and test.inertial_number to 1e-4 for a strictly quasi-static curve.
name: biaxial_clumps_2d
dim: 2
seed: 1
engine:
  local_damping: 0.7          # PFC-style damping for quasi-static loading
materials:
  - name: sand
    density: 2650             # kg/m^3 (quartz)
    kn: 5.0e7                 # N/m per metre of thickness, as biaxial_2d
    friction: 0.5
specimen:
  shape: box
  size: [0.04, 0.08]          # width x height [m]; y is the axial direction
  psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}   # equivalent radii (disk of a clump's area)
  grains: {type: elongated, aspect_ratio: 1.8, pebbles: 2}
  porosity: 0.2               # densified to this, then consolidated
  method: contraction         # clumps are densified by contraction of the placed cloud
  recipe: dense
test:
  type: biaxial
  sigma3: [100.0e3, 200.0e3]
  strain_rate: auto           # the rate of test.inertial_number at sigma3
  # half biaxial_2d's: elongated grains dilate fast (d eps_v / d eps1 down to -1.8), so the
  # side lines open at up to three times the axial rate; the servo's speed cap (twice the
  # axial rate of I = 1e-3, tidem.lab.servo) allows that only at a lower axial rate
  inertial_number: 5.0e-4
  max_strain: 0.1
  membrane: 0.05              # side line stiffness / platen stiffness
  ramp_steps: 500
output:
  history_every: 500
  snapshot_every: 0           # snapshots at the end of each phase
smoke:                        # --smoke: about 150 clumps, two pressures, 1 % strain (seconds)
  specimen.size: [0.02, 0.03]
  test.inertial_number: 2.0e-3
  test.max_strain: 0.01
  test.ramp_steps: 100
  output.history_every: 50
