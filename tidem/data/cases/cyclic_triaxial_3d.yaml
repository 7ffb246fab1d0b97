# Cyclic triaxial loading of about 1150 spheres in a 20 mm x 40 mm cylinder with
# a soft membrane (5 % of the platens' stiffness, seed 003): consolidated to
# P = 200 kPa, a monotonic triaxial test on a copy of the sample gives the peak
# deviator q_peak, then q cycles 20 times between q_min = (1 - U_a) q_max and
# q_max = S_L q_peak, stress-controlled by the top platen's servo (seed 003 §2.4,
# Fig. 1).  Read as hysteresis loops and the accumulated plastic strain against
# the number of cycles with its fit by seed 003 eq. 8.  The sample is made as in
# triaxial_3d.yaml.  A few minutes on a laptop; `tidem run cyclic_triaxial_3d
# --smoke --out DIR` runs a small version.
#
# Paper sizes: seed 003 (12,596 spheres, fractal D = 2.6 from 8 to 60 mm, porosity
# 0.3, a 300 mm x 600 mm cylinder; P = 0.5, 1.0, 1.5, 2.0 MPa, S_L = 0.25-0.9,
# U_a = 0.25-1, N = 50; Table 1: density 2220, friction 0.352, rolling 0.9):
#   --set specimen.size=[0.3,0.6] --set specimen.psd.dmin=0.008 --set specimen.psd.dmax=0.06
#   --set specimen.porosity=0.3 --set test.pressure=1.0e6 --set test.cycles=50
#   --set test.inertial_number=1e-4 (a quasi-static reference test; hours of CPU).
name: cyclic_triaxial_3d
dim: 3
seed: 1
engine:
  local_damping: 0.7
materials:
  - name: rock
    density: 2650
    kn: 1.0e5                 # N/m: kn / (P d) = 200 at 200 kPa
    friction: 0.5
specimen:
  shape: cylinder
  size: [0.02, 0.04]          # diameter x height [m]
  psd: {type: fractal, dmin: 1.6e-3, dmax: 4.0e-3, D: 2.6}
  porosity: 0.38
  method: contraction
  recipe: dense
test:
  type: cyclic_triaxial
  pressure: 200.0e3
  S_L: 0.7                    # q_max = S_L q_peak
  U_a: 0.5                    # q_min = (1 - U_a) q_max
  cycles: 20
  membrane: 0.05
  strain_rate: auto           # of the monotonic reference test that measures q_peak
  inertial_number: 1.0e-3
  reference_max_strain: 0.1
  reference_post_peak_strain: 0.02
output:
  history_every: 200
smoke:                        # --smoke: about 400 spheres, q_peak at 1 % strain, 4 cycles
  specimen.size: [0.014, 0.028]
  test.cycles: 4
  test.inertial_number: 2.0e-3
  test.reference_max_strain: 0.01
  output.history_every: 50
