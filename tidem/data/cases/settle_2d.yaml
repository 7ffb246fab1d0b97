# Gravity deposition of about 2500 disks into a 10 cm wide box (2D, unit thickness).
# Disks start at random, non-overlapping positions in the lower 36 cm and settle
# onto the floor; run `tidem run settle_2d --smoke --out DIR` for a quick check.
name: settle_2d
dim: 2
seed: 1
engine:
  local_damping: 0.2        # PFC-style damping: speeds up the settle, not a physical property
domain:
  lo: [0.0, 0.0]
  hi: [0.1, 0.4]
materials:
  - name: sand
    density: 2650           # kg/m^3 (quartz)
    kn: 5.0e5               # N/m per metre of thickness
    friction: 0.5
    restitution: 0.4
walls:
  - type: box
    lo: [0.0, 0.0]
    hi: [0.1, 0.4]
    open: [top]
particles:
  generator:
    type: random_box
    count: 2500
    lo: [0.0, 0.0]
    hi: [0.1, 0.36]
    psd: {type: uniform, rmin: 1.0e-3, rmax: 1.5e-3}
run:
  time: 0.4
  history_every: 200
  snapshot_every: 10000
  checkpoint_every: 20000
smoke:                      # --smoke: a small version for checks (seconds)
  particles.generator.count: 300
  particles.generator.hi: [0.1, 0.05]
  run.time: null
  run.steps: 4000
  run.history_every: 200
  run.snapshot_every: 2000
  run.checkpoint_every: 2000
