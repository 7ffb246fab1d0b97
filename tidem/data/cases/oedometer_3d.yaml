# Oedometer (confined compression) of about 680 spheres in seed 002's cell: a box
# of six walls, 20 mm x 20 mm x 12 mm, whose four side walls are fixed (the ring)
# as is the bottom platen; the top platen is servo-controlled (seed 001 eq. 9-14)
# through a loading, unloading and reloading programme, each stage held until the
# sample has settled (inertial number of the platen below 1e-5).  Read as void
# ratio against log sigma_v with the constrained modulus Es = d sigma_v / d eps
# between 500 and 1000 kPa (seed 002 §3: 120 MN/m2 for Karlsruhe sand).  The
# spheres are grown to size without friction and consolidated isotropically to the
# first stage.  Two minutes on a laptop; `tidem run oedometer_3d --smoke --out DIR`
# runs a small version.  A cylindrical ring: --set specimen.shape=cylinder
# --set "specimen.size=[0.024,0.012]" (diameter x height).
#
# Paper sizes: seed 002's oedometer is its triaxial cube (25 cm, six walls, the
# side walls fixed; 5,782 to 19,516 spheres, kn = ks = 2e7 N/m, mu = 10):
#   --set specimen.size=[0.25,0.25,0.25] --set specimen.count=9992 --set specimen.porosity=null
#   --set materials[0].kn=2e7 --set materials[0].friction=10
#   (and the sieve PSD given in triaxial_cube_3d.yaml).
name: oedometer_3d
dim: 3
seed: 3
engine:
  local_damping: 0.7
materials:
  - name: sand
    density: 2650
    kn: 1.0e6                 # N/m: kn / (sigma_v d) = 250 at 2 MPa
    friction: 0.5
specimen:
  shape: box                  # seed 002's cell; cylinder = a ring
  size: [0.02, 0.02, 0.012]   # x, y, z [m]; z is the loading direction
  psd: {type: uniform, rmin: 0.8e-3, rmax: 1.2e-3}
  porosity: 0.38
  method: expansion
  recipe: dense
test:
  type: oedometer
  stages: [100.0e3, 250.0e3, 500.0e3, 1000.0e3, 500.0e3, 250.0e3, 500.0e3, 1000.0e3, 2000.0e3]
  es_range: [500.0e3, 1000.0e3]   # seed 002's Es interval
  settle_I: 1.0e-5
output:
  history_every: 500
smoke:                        # --smoke: 250 spheres, five stages; the sample and material of
  seed: 2                     # the cube's smoke run (the same seed, size, count and kn: the
  materials[0].kn: 2.0e5      # same World, its kernels compiled once for both)
  specimen.size: [0.012, 0.012, 0.012]
  specimen.porosity: null
  specimen.count: 250
  test.stages: [100.0e3, 200.0e3, 100.0e3, 200.0e3, 400.0e3]
  test.es_range: null
  test.settle_I: 1.0e-4
  output.history_every: 100
