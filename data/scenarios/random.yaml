# Monte Carlo: seeded random layouts of boxes beside the path and a person
# who walks up to it, waits and walks off. One run per seed:
#   vigil sim data/scenarios/random.yaml --runs 200 --out DIR
name: random
robot: ../robots/omni_iiwa14/omni_iiwa14.yaml
rig: ../sensors/omni_iiwa14_rig.yaml
controller: ../controllers/nmpc.yaml
duration: 12.0
seed: 1
noise: true
resolution: 0.1
random: {boxes: 6, person: true}
reference:
  waypoints:
    - {t: 0.0, offset: [0.0, 0.0, 0.0]}
    - {t: 12.0, offset: [1.2, 0.0, 0.0]}
