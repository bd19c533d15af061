# Adversarial set (issue 14): a person who reaches in from the robot's shadow.
name: adversarial_reach_from_shadow
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
world: adversarial_reach_from_shadow_world.yaml
controller: ../controllers/nmpc.yaml
duration: 12.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 12.0, offset: [1.0, 0.0, 0.0]}
