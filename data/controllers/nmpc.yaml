# Vigil's default controller: the NMPC of the paper with its Section V-A
# parameters, solved by Vigil's SQP (solver: auto), and the tuned options
# of Ipopt, the reference backend (solver: ipopt). Format: README.md here.
controller: nmpc
Ts: 0.1
nmpc:
  Np: 10
  Qv: 5.0
  Qq: 0.01
  Qq_base: 0.0
  Qe_position: 200.0
  Qe_orientation: 150.0
  Re_factor: 100.0
  Rq: 0.0
  c_obstacle: 0.006
  f_obstacle: 20.0
  d_safety: 0.05
  slack_l1: 1000.0
  slack_l2: 10000.0
  T_safety: 0.2
  barrier_delta_m: 0.01
  obstacle_cost_range_m: 0.4
  row_activation_m: 0.02
  obstacle_selection: case4
  budget_fraction: 0.8
  max_solves: 3
  solver: auto
ipopt:
  max_iterations: 300
  tolerance: 1.0e-4
  hessian: exact
  mu_strategy: monotone
  mu_init: 3.0e-4
  resume_mu_init: 1.0e-3
  cold_mu_init: 0.1
  bound_push: 1.0e-6
  fast_steps: true
  mumps_scaling: 0
  reuse_structure: true
sqp:
  max_iterations: 30
  tolerance: 1.0e-4
  qp_tolerance: 1.0e-8
  qp_tolerance_ratio: 1.0e-2
  qp_tolerance_max: 1.0e-4
  qp_max_iterations: 60
