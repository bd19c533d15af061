# Baseline (b): speed and separation monitoring per ISO/TS 15066: the
# tracker's speed scaled so that the protective separation distance
# S_p = S_h + S_r + S_s + C + Z_d + Z_r stays within the robot's clearance
# (control/baselines.h).
controller: separation_monitoring
Ts: 0.1
separation_monitoring:
  k_position: 2.0
  k_orientation: 2.0
  damping: 0.05
  k_home: 0.5
  human_speed_mps: 1.6
  reaction_time_s: 0.1
  intrusion_m: 0.0
  sensing_uncertainty_m: 0.02
  robot_uncertainty_m: 0.01
