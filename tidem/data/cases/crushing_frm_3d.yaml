# Weibull statistics of crushable spheres (seed 003 §2.2): 200 spheres of 10 mm and
# 200 of 20 mm, each between its size's pair of rigid platens closing at a constant
# speed, break by fragment replacement when their octahedral shear stress (eq. 3-4,
# from the platens' contact forces) passes the strength drawn for them by eq. 6 with
# seed 003 Table 1's modulus m = 2.65 and a size effect n_d = 3.  Between platens
# q = sqrt(2) / (2 pi) F / r^2, eq. 5's crushing strength F / d^2 up to a constant, so
# the q at which each sphere broke is its crushing strength: each size's survival
# curve is fitted by the Weibull law (modulus within 15 % of 2.65 expected) and the
# two characteristic strengths give the size-effect exponent n_d / m = 1.13.
# The platens close so that q of the 10 mm spheres rises 0.4 % of their characteristic
# strength between two stress checks (test.load_step), the measure's resolution; the
# fragments are removed as soon as they are made (the statistics are of the parents).
# Writes survival.png (survival against q, the fits and the input law), results.csv
# (one row per sphere), force_displacement.png and summary.json.  A few minutes on a
# laptop; `tidem run crushing_frm_3d --smoke --out DIR` crushes 30 per size, coarser.
# Seed 003's rock: --set breakage.sigma0=12e6 --set breakage.d0=0.028 with the sizes
# of its sample, e.g. --set "test.sizes=[0.008,0.016]".
name: crushing_frm_3d
dim: 3
seed: 1
engine:
  local_damping: 0.7
materials:
  - name: rock
    density: 2220             # kg/m^3 (seed 003 Table 1)
    kn: 3.0e6                 # N/m
    friction: 0.3
test:
  type: particle_crushing
  sizes: [0.01, 0.02]
  per_size: 200
  load_step: 0.004
breakage:
  model: frm
  m: 2.65                     # Weibull modulus (seed 003 Table 1)
  sigma0: 1.0e6               # Pa, characteristic strength at d0
  d0: 0.01                    # m
  n_d: 3.0
  check_every: 5
output:
  plots: true
smoke:                        # --smoke: 30 spheres per size, a coarser load step
  test.per_size: 30
  test.load_step: 0.02
