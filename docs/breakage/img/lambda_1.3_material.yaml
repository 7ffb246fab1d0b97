# crushable clusters calibrated on Marsal's law P = eta d^lambda (tidem.breakage.marsal)
material:
  name: rock
  density: 2650.0
  kn: 1000000000.0
  ks: 1000000000.0
  friction: 0.5
  damping_ratio: 0.0
  stiffness: contact
  rolling_friction: 0.0
bond:
  modulus: 1000000000.0
  tensile_strength: 5220960.258748359
  d_ref: 0.05
  size_exponent: -0.7129657614240617
  cohesion_ratio: 1.0
  friction_angle: 0.0
  stiffness_ratio: 1.0
  radius_multiplier: 1.0
  gap: 0.27777877777777776
marsal:
  target:
    eta: 500000.0
    exponent: 1.3
  fit:
    eta: 496615.9032736653
    exponent: 1.2986196339080713
    r2: 0.99998702625783
  converged: true
  dim: 2
  thickness: size
  sizes:
  - 0.025
  - 0.05000000000000002
  - 0.10000000000000003
  loads:
  - 4133.967125197479
  - 10112.338904551158
  - 25015.773968956306
