# Adversarial set (issue 14): a person at 1.6 m/s from behind an occluder.
# The end-effector moves 1 m forwards in 12 s.
name: adversarial_occluder_sprint
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
world: adversarial_occluder_sprint_world.yaml
controller: ../controllers/nmpc.yaml
duration: 12.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 12.0, offset: [1.0, 0.0, 0.0]}
