# A second robot end to end: a fixed-base KUKA LBR Med 7 on a table (its
# sphere model fitted by `vigil robot init`), the real ZED2i's pose as its
# one camera, and a person who reaches into the end-effector's path while
# it moves 40 cm sideways. Format: README.md here.
name: med7_table
robot: ../robots/lbr_med7/lbr_med7_on_table.yaml
rig: ../sensors/lbr_med7_rig.yaml
world: med7_table_world.yaml
controller: ../controllers/nmpc.yaml
duration: 20.0
seed: 1
noise: true
resolution: 0.1
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 20.0, offset: [0.0, 0.4, 0.0]}
