# A small work cell: floor, a wall on the robot's right, a table ahead with
# a box on it, and a person who walks up on the left, reaches towards the
# arm's workspace and leaves. Format: data/worlds/README.md.
objects:
  - name: floor
    plane: {normal: [0, 0, 1]}
  - name: wall
    box: {size: [6.0, 0.1, 2.5]}
    xyz: [1.0, -1.6, 1.25]
  - name: table
    box: {size: [0.8, 1.2, 0.75]}
    xyz: [1.9, 0.0, 0.375]
  - name: parcel
    box: {size: [0.3, 0.4, 0.25]}
    xyz: [1.75, 0.2, 0.875]
    rpy: [0, 0, 0.4]
  - name: pillar
    capsule: {p0: [0, 0, 0], p1: [0, 0, 2.2], radius: 0.15}
    xyz: [-1.5, 1.2, 0]
  - name: person
    human:
      height: 1.78
      path:
        - {t: 0.0, xy: [2.8, 2.0]}
        - {t: 4.0, xy: [1.0, 0.9]}
        - {t: 9.0, xy: [1.0, 0.9]}
        - {t: 13.0, xy: [3.0, 2.5]}
      reach:
        - {t: [4.5, 8.0], target: [0.7, 0.2, 1.0]}
