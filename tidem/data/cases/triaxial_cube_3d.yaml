# Triaxial compression of 800 spheres in an 18 mm cube of six walls (seed 002's
# cell): the four side walls are each servo-controlled to sigma3 (seed 001
# eq. 9-14), the top and bottom platens approach each other at the rate of an
# inertial number of 1e-3 to 10 % axial strain; every wall is frictionless.  The
# spheres are placed small and grown to their size (radius expansion) without
# friction, then consolidated to each pressure.  A few minutes on a laptop;
# `tidem run triaxial_cube_3d --smoke --out DIR` runs a small version.
#
# Paper sizes: seed 002 (Karlsruhe sand up-scaled by usc = 20 / 25 / 30 in a
# 25 cm cube: 19,516 / 9,992 / 5,782 spheres; kn = ks = 2e7 N/m, mu = 10;
# sigma3 = 100 and 1000 kPa):
#   --set specimen.size=[0.25,0.25,0.25] --set specimen.count=9992
#   --set "specimen.psd={type: sieve, sizes: [2.5e-3, 5e-3, 10e-3, 15e-3, 22.5e-3], passing: [0, 0.1, 0.6, 0.95, 1]}"
#   --set materials[0].kn=2e7 --set materials[0].friction=10 --set "test.sigma3=[100e3,1000e3]"
# (the sieve curve: Karlsruhe sand's D10 = 0.24 mm, D60 = 0.443 mm times 25).
name: triaxial_cube_3d
dim: 3
seed: 2
engine:
  local_damping: 0.7
materials:
  - name: sand
    density: 2650             # kg/m^3 (quartz; seed 002: 26.5 kN/m^3)
    kn: 2.0e5                 # N/m: kn / (sigma3 d) = 1000 at 100 kPa
    friction: 0.5
specimen:
  shape: box
  size: [0.018, 0.018, 0.018] # x, y, z [m]; z is the axial direction
  psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}
  count: 800                  # the porosity follows: about 0.40 in this cube
  method: expansion
  recipe: dense
test:
  type: triaxial_cube
  sigma3: [100.0e3, 300.0e3]
  strain_rate: auto
  inertial_number: 1.0e-3
  max_strain: 0.1
  ramp_steps: 500
output:
  history_every: 500
smoke:                        # --smoke: about 250 spheres, one pressure, 1 % strain
  specimen.size: [0.012, 0.012, 0.012]
  specimen.count: 250
  test.sigma3: [100.0e3]
  test.inertial_number: 2.0e-3
  test.max_strain: 0.01
  test.ramp_steps: 100
  output.history_every: 50
