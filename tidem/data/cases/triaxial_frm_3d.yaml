# Crushable triaxial: the triaxial_3d cell (a 14 mm x 28 mm cylinder, about 400
# spheres, a 5 % membrane) with Weibull fragment replacement (seed 003 §2.2): a
# sphere whose octahedral shear stress (eq. 3-4, from its contact forces) passes
# its strength, drawn by eq. 6 with the modulus of seed 003 Table 1 (m = 2.65)
# and a size effect n_d = 3, is replaced by the 14 Apollonian fragments, which
# carry its mass and grow in four steps towards the size of their mass as far as
# the room around them lets them (breakage.growth: free; `full` grows them to it
# whatever they overlap, which loosens the sample; `capped` into the free space plus
# breakage.growth_overlap of their radius per stage: docs/breakage/frm.md, "Growth").
# The characteristic strength is scaled to the cell's pressures (0.6 MPa at 3 mm,
# where seed 003 has 12 MPa at 28 mm for 0.5-2 MPa);
# spheres under 2.4 mm do not break (seed 003: 8 mm), which bounds how small the
# fragments get (and the time step with them).  At 100 and 300 kPa; each run's
# summary gives the breakages and Marsal's B_m (seed 003 eq. 11), Hardin's B_r
# and Einav's B_r*.  `--set breakage.model=none` runs the same sample unbreakable;
# scripts/frm_triaxial.py runs both and draws docs/breakage/frm.md's figures.
#
# Seed 003's sizes (hours of CPU): the triaxial_3d header's --set lines, with
#   --set breakage.sigma0=12e6 --set breakage.d0=0.028 --set breakage.d_min=0.008
name: triaxial_frm_3d
dim: 3
seed: 1
engine:
  local_damping: 0.7
materials:
  - name: rock
    density: 2220             # kg/m^3 (seed 003 Table 1)
    kn: 1.0e5                 # N/m
    friction: 0.5
specimen:
  shape: cylinder
  size: [0.014, 0.028]        # diameter x height [m]
  psd: {type: fractal, dmin: 1.6e-3, dmax: 4.0e-3, D: 2.6}
  porosity: 0.38
  method: contraction
  recipe: dense
test:
  type: triaxial
  sigma3: [100.0e3, 300.0e3]
  membrane: 0.05
  strain_rate: auto
  inertial_number: 2.0e-3
  max_strain: 0.06
  ramp_steps: 200
breakage:
  model: frm
  m: 2.65                     # Weibull modulus (seed 003 Table 1)
  sigma0: 0.6e6               # Pa, characteristic strength at d0
  d0: 3.0e-3                  # m
  n_d: 3.0
  d_min: 2.4e-3               # m, smallest breakable diameter
  check_every: 50
output:
  history_every: 200
  snapshot_field: generation
smoke:                        # --smoke: one pressure, 1 % strain
  test.sigma3: [300.0e3]
  test.max_strain: 0.01
  test.ramp_steps: 100
  output.history_every: 50
