# The paper's Fig. 4 / Section V-B test with obstacle selection case 2: the
# end-effector moves 2 m forwards with a 5 cm vertical wave while the
# platform drives it between two groups of obstacle spheres. Format:
# README.md here.
name: paper_static_case2
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
world: paper_static_world.yaml
controller: ../controllers/nmpc.yaml
obstacle_selection: case2
duration: 20.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 20.0, offset: [2.0, 0.0, 0.0]}
  wave: {amplitude: [0.0, 0.0, 0.05], period: 10.0}
