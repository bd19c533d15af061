# Vigil's default robot: KUKA LBR iiwa 14 R820 on a Clearpath Ridgeback
# omnidirectional base, 10 DoF (base x, y, yaw + 7 arm joints), in the spirit
# of the paper's KUKA OmniRob + LWR IV. Format: data/robots/README.md.
name: omni_iiwa14
urdf: omni_iiwa14.urdf
end_effector: iiwa_link_ee
base: omni

# Elbow bent, wrist tilted: away from the joint limits and the straight-arm
# singularity; self-collision free (vigil robot check reports the clearance).
home:
  base_x: 0.0
  base_y: 0.0
  base_yaw: 0.0
  iiwa_joint_1: 0.0
  iiwa_joint_2: 0.6
  iiwa_joint_3: 0.0
  iiwa_joint_4: -1.5
  iiwa_joint_5: 0.0
  iiwa_joint_6: 0.9
  iiwa_joint_7: 0.0

# Velocity limits: KUKA's LBR iiwa 14 R820 specification (A1 85, A2 85,
# A3 100, A4 75, A5 130, A6 135, A7 135 deg/s), the same values as the URDF.
# Acceleration limits: the drake:acceleration values of Drake's iiwa14 model
# (manipulation/models/iiwa_description, BSD-3).
# Base: the Ridgeback's top speed is 1.1 m/s (Clearpath's specification);
# Vigil uses 1 m/s and 1 rad/s with 1 m/s² and 1 rad/s², as in the issue and
# well inside what the platform can do. Base position is unbounded.
limits:
  base_x: {velocity: 1.0, acceleration: 1.0}
  base_y: {velocity: 1.0, acceleration: 1.0}
  base_yaw: {velocity: 1.0, acceleration: 1.0}
  iiwa_joint_1: {velocity: 1.4835298641951802, acceleration: 8.57}
  iiwa_joint_2: {velocity: 1.4835298641951802, acceleration: 8.57}
  iiwa_joint_3: {velocity: 1.7453292519943295, acceleration: 8.74}
  iiwa_joint_4: {velocity: 1.3089969389957472, acceleration: 11.36}
  iiwa_joint_5: {velocity: 2.2689280275926285, acceleration: 12.23}
  iiwa_joint_6: {velocity: 2.356194490192345, acceleration: 15.72}
  iiwa_joint_7: {velocity: 2.356194490192345, acceleration: 15.72}

# Sphere model (paper, Section IV-A and Fig. 3). Centres in the link frame [m].
spheres:
  # The base: a 4 x 3 grid over the Ridgeback's collision box (x +-0.466,
  # y +-0.395, z 0.004..0.28 in base_link). Each sphere covers its 0.233 x
  # 0.263 x 0.276 m cell (half-diagonal 0.2235 m) plus an 0.0765 m margin,
  # so every point within 7.6 cm of the base is inside a sphere: the
  # paper's deliberately oversized base spheres (tests/robot/default_robot_test.cc).
  base_link:
    - {centre: [-0.3495, -0.2633, 0.142], radius: 0.30}
    - {centre: [-0.3495, 0.0, 0.142], radius: 0.30}
    - {centre: [-0.3495, 0.2633, 0.142], radius: 0.30}
    - {centre: [-0.1165, -0.2633, 0.142], radius: 0.30}
    - {centre: [-0.1165, 0.0, 0.142], radius: 0.30}
    - {centre: [-0.1165, 0.2633, 0.142], radius: 0.30}
    - {centre: [0.1165, -0.2633, 0.142], radius: 0.30}
    - {centre: [0.1165, 0.0, 0.142], radius: 0.30}
    - {centre: [0.1165, 0.2633, 0.142], radius: 0.30}
    - {centre: [0.3495, -0.2633, 0.142], radius: 0.30}
    - {centre: [0.3495, 0.0, 0.142], radius: 0.30}
    - {centre: [0.3495, 0.2633, 0.142], radius: 0.30}
  # The arm: the dense sphere set of Drake's iiwa14_spheres_dense_collision.urdf
  # (46 spheres), unchanged.
  iiwa_link_0:
    - {centre: [0.0, 0.0, 0.03], radius: 0.12}
    - {centre: [-0.08, 0.0, 0.103], radius: 0.08}
    - {centre: [-0.08, 0.0, 0.04], radius: 0.08}
    - {centre: [0.0, 0.0, 0.14], radius: 0.1}
  iiwa_link_1:
    - {centre: [0.0, 0.0, -0.0005], radius: 0.08}
    - {centre: [0.01, -0.025, 0.0425], radius: 0.075}
    - {centre: [-0.01, -0.025, 0.0425], radius: 0.075}
    - {centre: [0.01, -0.045, 0.1025], radius: 0.07}
    - {centre: [-0.01, -0.045, 0.1025], radius: 0.07}
  iiwa_link_2:
    - {centre: [0, 0, -0.01], radius: 0.095}
    - {centre: [0, 0, 0.045], radius: 0.09}
    - {centre: [-0.01, 0.04, 0.054], radius: 0.07}
    - {centre: [-0.01, 0.09, 0.04], radius: 0.065}
    - {centre: [-0.01, 0.13, 0.02], radius: 0.065}
    - {centre: [0.01, 0.04, 0.054], radius: 0.07}
    - {centre: [0.01, 0.09, 0.04], radius: 0.065}
    - {centre: [0.01, 0.13, 0.02], radius: 0.065}
    - {centre: [0.0, 0.18, 0], radius: 0.075}
  iiwa_link_3:
    - {centre: [0, 0, 0.0355], radius: 0.075}
    - {centre: [0.01, 0.023, 0.0855], radius: 0.06}
    - {centre: [0.01, 0.048, 0.1255], radius: 0.055}
    - {centre: [0.01, 0.056, 0.1755], radius: 0.06}
    - {centre: [-0.01, 0.023, 0.0855], radius: 0.06}
    - {centre: [-0.01, 0.048, 0.1255], radius: 0.055}
    - {centre: [-0.01, 0.056, 0.1755], radius: 0.06}
    - {centre: [0, 0.045, 0.2155], radius: 0.075}
    - {centre: [0, 0, 0.2155], radius: 0.075}
  iiwa_link_4:
    - {centre: [0, 0.01, 0.046], radius: 0.078}
    - {centre: [0.01, 0.06, 0.052], radius: 0.06}
    - {centre: [0.01, 0.12, 0.034], radius: 0.065}
    - {centre: [-0.01, 0.06, 0.052], radius: 0.06}
    - {centre: [-0.01, 0.12, 0.034], radius: 0.065}
    - {centre: [0, 0.184, 0], radius: 0.075}
  iiwa_link_5:
    - {centre: [0, 0, 0.0335], radius: 0.075}
    - {centre: [-0.012, 0.031, 0.0755], radius: 0.05}
    - {centre: [0.012, 0.031, 0.0755], radius: 0.05}
    - {centre: [-0.012, 0.06, 0.1155], radius: 0.04}
    - {centre: [0.012, 0.06, 0.1155], radius: 0.04}
    - {centre: [-0.01, 0.065, 0.1655], radius: 0.04}
    - {centre: [0.01, 0.065, 0.1655], radius: 0.04}
    - {centre: [-0.012, 0.065, 0.1855], radius: 0.035}
    - {centre: [0.012, 0.065, 0.1855], radius: 0.035}
  iiwa_link_6:
    - {centre: [0, 0, -0.059], radius: 0.055}
    - {centre: [0, -0.03, 0.011], radius: 0.065}
    - {centre: [0, 0.0, 0], radius: 0.08}
  iiwa_link_7:
    - {centre: [0, 0, 0.001], radius: 0.06}

# Pairs on one rigid body or on bodies joined by one joint are never checked
# (eqs. 14-16). As Drake does, the wrist (links 5, 6, 7) is one group: the
# real wrist reaches A6's +-120 deg limit without self-contact, but the dense
# spheres of links 5 and 7 overlap once |q6| passes about 1.7 rad, so their
# constraints would cut A6's range for nothing; the joint limit keeps them
# apart (tests/robot/default_robot_test.cc).
self_collision:
  exclude:
    - [iiwa_link_5, iiwa_link_7]
