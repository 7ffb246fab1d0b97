# Biaxial compression of crushable grains (2D, unit thickness): about 300 clusters of
# 7 disks held by parallel bonds (seed 004 §2.2: "an aggregate of several disks bound
# by breakable parallel bonds"; tidem.breakage.clusters), cut from a dense packing by
# random convex polygons, their circumscribed diameters uniform in 4-6 mm
# (specimen.psd gives their radii), in a 4 cm x 8 cm box of four lines, the side
# lines servo-controlled to sigma3, the platens strain-controlled at an inertial
# number (of the clusters' size) of 1e-3, to 8 % axial strain.  The clusters are
# placed at full size and random orientations in an enlarged box and densified
# frictionless by moving whole clusters (tidem.breakage.clusters.contract_clusters),
# then consolidated to each pressure.  Each run's history has the breakage
# bookkeeping (B_g, the mass fraction of clusters split into two or more fragments,
# seed 004 Fig. 2; broken bonds; fragments); its summary the fragments' size
# distribution by mass before and after; the snapshots colour every disk by its
# state (0 intact cluster, 1 fragment, 2 loose disk).  More breakage at the higher
# pressure is the trend of seed 004 §2.1.
# `--set specimen.grains.bond.tensile_strength=1e12` runs the same sample unbreakable.
# A few minutes on a laptop; `tidem run biaxial_clusters_2d --smoke --out DIR` is small.
name: biaxial_clusters_2d
dim: 2
seed: 1
engine:
  local_damping: 0.7
materials:
  - name: rock
    density: 2650
    kn: 5.0e7                 # N/m per metre of thickness
    friction: 0.5
specimen:
  shape: box
  size: [0.04, 0.08]
  psd: {type: uniform, rmin: 2.0e-3, rmax: 3.0e-3}    # circumscribed radii of the clusters
  grains:
    type: cluster
    kind: polygon
    elements: 7
    templates: 4
    jitter: 0.1
    bond:
      modulus: 5.0e7          # Pa: bond kn A = E_b for touching equal disks (2D), = the contact kn
      tensile_strength: 1.5e6 # Pa
      d_ref: 0.005
  porosity: 0.25              # of the disks, densified to this, then consolidated
  method: contraction
  recipe: dense
test:
  type: biaxial
  sigma3: [100.0e3, 400.0e3]
  strain_rate: auto
  inertial_number: 1.0e-3
  max_strain: 0.08
  membrane: 0.05
  ramp_steps: 500
output:
  history_every: 500
  snapshot_field: broken
smoke:                        # --smoke: 56 clusters, 2 % strain, sheared three times faster
  specimen.size: [0.02, 0.03]
  test.max_strain: 0.02
  test.inertial_number: 3.0e-3
  test.ramp_steps: 100
  output.history_every: 500
