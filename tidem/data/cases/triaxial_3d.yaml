# Triaxial compression of about 1150 spheres in a cylinder 20 mm wide and 40 mm
# high (seed 001's cell) at two confining pressures.  The lateral wall is a soft
# membrane: its contact stiffness is 5 % of the platens' (seed 003), servoed
# radially to sigma3 (seed 001 eq. 9-14); the platens approach each other at the
# rate of an inertial number of 1e-3 to 10 % axial strain.  The size distribution
# is fractal with D = 2.6 (seed 003 eq. 7) over a narrower range than the paper's.
# The spheres are placed in the cuboid of the cylinder's height and volume, mapped
# into the cylinder and contracted to the target porosity (seed 003 §2.3), without
# friction (dense recipe), then consolidated to each pressure.  A few minutes on a
# laptop; `tidem run triaxial_3d --smoke --out DIR` runs a small version.
#
# Paper sizes: seed 003 (12,596 spheres, fractal D = 2.6 from 8 to 60 mm, porosity
# 0.3, a 300 mm x 600 mm cylinder, membrane 5 %, P = 0.5-2 MPa):
#   --set specimen.size=[0.3,0.6] --set specimen.psd.dmin=0.008 --set specimen.psd.dmax=0.06
#   --set specimen.porosity=0.3 --set "test.sigma3=[0.5e6,1.0e6,1.5e6,2.0e6]"
#   (and the material of seed 003 Table 1: density 2220, friction 0.352; hours of CPU).
# Seed 001 (2,819 spheres of 0.15-0.2 mm in this 20 mm x 40 mm cell, sigma3 = 1 MPa,
# friction 0.5, an unload-reload loop): --set "specimen.psd={type: uniform, rmin: 0.5e-3,
# rmax: 0.7e-3}" --set test.sigma3=1.0e6 --set test.unload_at=0.05 (up-scaled grains).
name: triaxial_3d
dim: 3
seed: 1
engine:
  local_damping: 0.7          # PFC-style damping for quasi-static loading
materials:
  - name: rock
    density: 2650             # kg/m^3
    kn: 1.0e5                 # N/m: kn / (sigma3 d) = 400 at 100 kPa
    friction: 0.5
specimen:
  shape: cylinder
  size: [0.02, 0.04]          # diameter x height [m]
  psd: {type: fractal, dmin: 1.6e-3, dmax: 4.0e-3, D: 2.6}
  porosity: 0.38              # contracted to this, then consolidated
  method: contraction
  recipe: dense
test:
  type: triaxial
  sigma3: [100.0e3, 200.0e3]
  membrane: 0.05              # lateral wall stiffness / platen stiffness (seed 003)
  strain_rate: auto           # the rate of test.inertial_number at sigma3
  inertial_number: 1.0e-3
  max_strain: 0.1
  ramp_steps: 500
output:
  history_every: 500
smoke:                        # --smoke: about 400 spheres, one pressure, 1 % strain
  specimen.size: [0.014, 0.028]
  test.sigma3: [100.0e3]
  test.inertial_number: 2.0e-3
  test.max_strain: 0.01
  test.ramp_steps: 100
  output.history_every: 50
