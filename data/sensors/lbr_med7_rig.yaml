# The Med7-on-a-table cell's camera: the real ZED2i of data/real/lbr_med7_zed2i
# (its registered pose relative to the arm's base, raised by the table's
# 0.75 m, and its intrinsics at half resolution, 480x270), simulated with
# Vigil's default stereo-like noise. Format: README.md here.
floor: {z: 0.0}
sensors:
  - name: zed_left
    type: depth_camera
    mount: world
    xyz: [0.711807370, -0.964991152, 1.879268289]
    rpy: [-2.014458844, -0.272455391, 1.017235593]
    optical_frame: true
    width: 480
    height: 270
    fx: 267.3132629394531
    fy: 267.3132629394531
    cx: 239.04231262207031
    cy: 130.49717712402344
    depth_scale: 0.001
    min_range: 0.3
    max_range: 6.0
