# A dead end (dead_end_world.yaml): the reference runs on through a wall;
# the robot stops short of it, never touching, and reports itself blocked
# within about a second of coming to rest (tests/apps runs it whole).
name: dead_end
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
world: dead_end_world.yaml
controller: ../controllers/nmpc.yaml
duration: 6.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 6.0, offset: [1.5, 0.0, 0.0]}
