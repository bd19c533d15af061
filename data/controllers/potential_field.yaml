# Baseline (a): Khatib-style potential field with null-space projection,
# a bounded secondary motion and task-priority saturation. eta and
# k_damping were tuned on data/scenarios/random.yaml's first three layouts
# (not on the paper scenarios it is judged on): eta 0.01/0.02/0.04 x
# k_damping 0/1, median largest position error 4.6 / 8.2 / 7.6 / 10.2 /
# 11.8 / 9.1 cm, no collision in any; the approach damping only hurt there.
controller: potential_field
Ts: 0.1
potential_field:
  k_position: 2.0
  k_orientation: 2.0
  damping: 0.05
  k_home: 0.5
  eta: 0.01
  rho0_m: 0.4
  k_damping: 0.0
  max_secondary: 0.5
