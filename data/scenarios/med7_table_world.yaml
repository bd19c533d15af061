# The Med7-on-a-table cell: the floor, a shelf behind the table, and a
# person who walks up to the table from the camera's side, reaches into
# the end-effector's path, and leaves. Format: ../worlds/README.md.
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: shelf
    box: {size: [0.4, 1.6, 1.8]}
    xyz: [-1.2, 0.0, 0.9]
  - name: person
    human:
      height: 1.75
      path:
        - {t: 0.0, xy: [2.6, -1.2]}
        - {t: 5.0, xy: [1.0, 0.45]}
        - {t: 14.0, xy: [1.0, 0.45]}
        - {t: 18.0, xy: [2.8, 1.4]}
      reach:
        - {t: [7.0, 13.0], target: [0.66, 0.34, 1.2]}
      blend: 1.0
