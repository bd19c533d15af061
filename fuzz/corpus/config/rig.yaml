# The paper's sensor set-up (Fig. 2) on Vigil's default robot: two Kinect
# depth cameras observing the space around the arm, and two planar laser
# scanners at opposite base corners monitoring a plane all around the
# platform near the floor. Format: data/sensors/README.md.
# The cell's floor plane (world z): returns within their noise margin of it
# are floor, not obstacle.
floor: {z: 0.0}
sensors:
  # Kinect v1: 640x480, fx = fy = 525 px (the PCL data's fitted intrinsics),
  # 0.4-5 m, depth in millimetres. Both on a mast behind the arm, 1.6 m above
  # the base frame, 40 deg down, one turned 45 deg left and one 45 deg right:
  # together they watch the space on both sides of and in front of the arm,
  # with the arm itself partly in view.
  - name: kinect_left
    type: depth_camera
    mount: base_link
    xyz: [-0.30, 0.05, 1.60]
    rpy: [0.0, 0.6981, 0.7854]
    width: 640
    height: 480
    fx: 525.0
    fy: 525.0
    cx: 319.5
    cy: 239.5
    depth_scale: 0.001
    min_range: 0.4
    max_range: 5.0
    noise: {sigma_base: 0.0012, sigma_quadratic: 0.0019, sigma_offset: 0.4, dropout: 0.01}
  - name: kinect_right
    type: depth_camera
    mount: base_link
    xyz: [-0.30, -0.05, 1.60]
    rpy: [0.0, 0.6981, -0.7854]
    width: 640
    height: 480
    fx: 525.0
    fy: 525.0
    cx: 319.5
    cy: 239.5
    depth_scale: 0.001
    min_range: 0.4
    max_range: 5.0
    noise: {sigma_base: 0.0012, sigma_quadratic: 0.0019, sigma_offset: 0.4, dropout: 0.01}
  # Safety laser scanners (SICK S300 class): 270 deg in 0.5 deg steps = 541
  # beams, 0.05-10 m, at the front-left and rear-right corners, 0.15 m above
  # the base frame, together seeing all around the platform.
  - name: laser_front
    type: laser_scanner
    mount: base_link
    xyz: [0.48, 0.41, 0.15]
    rpy: [0.0, 0.0, 0.7854]
    angle_min: -2.35619449
    angle_max: 2.35619449
    angle_increment: 0.00872664626
    min_range: 0.05
    max_range: 10.0
    noise: {sigma_base: 0.01, dropout: 0.002}
  - name: laser_rear
    type: laser_scanner
    mount: base_link
    xyz: [-0.48, -0.41, 0.15]
    rpy: [0.0, 0.0, -2.3562]
    angle_min: -2.35619449
    angle_max: 2.35619449
    angle_increment: 0.00872664626
    min_range: 0.05
    max_range: 10.0
    noise: {sigma_base: 0.01, dropout: 0.002}
