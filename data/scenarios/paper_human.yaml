# The paper's Figs. 6-8: the end-effector moves 1 m forwards past a wall on
# the right while a person walks up, reaches into its path and leaves.
# Vigil's main job: `./scripts/quickstart` runs this one.
name: paper_human
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
world: paper_human_world.yaml
controller: ../controllers/nmpc.yaml
duration: 20.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 20.0, offset: [1.0, 0.0, 0.0]}
