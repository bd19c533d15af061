# Baseline (b): speed and separation monitoring (slow down, then stop).
controller: separation_monitoring
Ts: 0.1
separation_monitoring:
  k_position: 2.0
  k_orientation: 2.0
  damping: 0.05
  k_home: 0.5
  d_stop_m: 0.1
  d_slow_m: 0.5
