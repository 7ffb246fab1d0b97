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
  tensile_strength: 5054976.823140562
  d_ref: 0.05
  size_exponent: -0.3060756083827527
  cohesion_ratio: 1.0
  friction_angle: 0.0
  stiffness_ratio: 1.0
  radius_multiplier: 1.0
  gap: 0.27777877777777776
marsal:
  target:
    eta: 1600000.0
    exponent: 1.7
  fit:
    eta: 1599940.586155836
    exponent: 1.6995011760135401
    r2: 0.9999990339295731
  converged: true
  dim: 2
  thickness: size
  sizes:
  - 0.025
  - 0.05000000000000002
  - 0.10000000000000003
  loads:
  - 3031.7356802375866
  - 9827.005747990834
  - 31981.070609046496
