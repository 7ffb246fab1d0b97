# Gravity deposition of about 3000 spheres into a 6 cm x 6 cm box.
# Spheres start at random, non-overlapping positions in the lower 9 cm and settle
# onto the floor; run `tidem run settle_3d --smoke --out DIR` for a quick check.
name: settle_3d
dim: 3
seed: 1
engine:
  local_damping: 0.2        # PFC-style damping: speeds up the settle, not a physical property
domain:
  lo: [0.0, 0.0, 0.0]
  hi: [0.06, 0.06, 0.12]
materials:
  - name: sand
    density: 2650           # kg/m^3 (quartz)
    kn: 1.0e5               # N/m
    friction: 0.5
    restitution: 0.4
walls:
  - type: box
    lo: [0.0, 0.0, 0.0]
    hi: [0.06, 0.06, 0.12]
    open: [top]
particles:
  generator:
    type: random_box
    count: 3000
    lo: [0.0, 0.0, 0.0]
    hi: [0.06, 0.06, 0.09]
    psd: {type: uniform, rmin: 1.5e-3, rmax: 2.0e-3}
run:
  time: 0.2
  history_every: 500
  snapshot_every: 20000
  checkpoint_every: 40000
smoke:                      # --smoke: a small version for checks (seconds)
  particles.generator.count: 300
  particles.generator.hi: [0.06, 0.06, 0.008]
  run.time: null
  run.steps: 4000
  run.history_every: 200
  run.snapshot_every: 2000
  run.checkpoint_every: 2000
