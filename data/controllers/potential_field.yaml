# Baseline (a): Khatib-style potential field with null-space projection.
controller: potential_field
Ts: 0.1
potential_field:
  k_position: 2.0
  k_orientation: 2.0
  damping: 0.05
  k_home: 0.5
  eta: 0.02
  rho0_m: 0.4
  k_damping: 1.0
  max_secondary: 0.5
