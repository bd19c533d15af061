# Written by `vigil robot init` from lbr_med7_on_table.urdf. Check every line marked ASSUMED before you trust it; format: data/robots/README.md
name: med7_on_table
urdf: lbr_med7_on_table.urdf
end_effector: lbr_link_ee
base: fixed
home:  # edited after `vigil robot init` (it writes zero, the straight-up singular pose): elbow bent
  lbr_A1: 0
  lbr_A2: 0.5
  lbr_A3: 0
  lbr_A4: -1.4
  lbr_A5: 0
  lbr_A6: 0.8
  lbr_A7: 0
limits:  # position and velocity from the URDF; ASSUMED: acceleration = 2.00 x velocity (full speed in 0.50 s), a cautious guess: replace with the maker's figures
  lbr_A1: {velocity: 1.710422667, acceleration: 3.420845334}
  lbr_A2: {velocity: 1.710422667, acceleration: 3.420845334}
  lbr_A3: {velocity: 1.745329252, acceleration: 3.490658504}
  lbr_A4: {velocity: 2.268928028, acceleration: 4.537856055}
  lbr_A5: {velocity: 2.443460953, acceleration: 4.886921906}
  lbr_A6: {velocity: 3.141592654, acceleration: 6.283185307}
  lbr_A7: {velocity: 3.141592654, acceleration: 6.283185307}
spheres:  # fitted to each link's collision meshes (visual where it has none): at most 8 per link, each holding every vertex of its share of the surface split to 20 mm edges
  table:  # 12 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 1136.711 l, the mesh encloses 600.000 l
    - {centre: [-0.24233, 0.20012, 0.18142], radius: 0.3736}
    - {centre: [0.24233, -0.20012, 0.18142], radius: 0.3736}
    - {centre: [0.24233, 0.20012, 0.56858], radius: 0.3736}
    - {centre: [-0.26273, 0.20464, 0.56286], radius: 0.36672}
    - {centre: [0.26273, 0.20464, 0.18714], radius: 0.36672}
    - {centre: [-0.26273, -0.20464, 0.18714], radius: 0.36672}
    - {centre: [0.26273, -0.20464, 0.56286], radius: 0.36672}
    - {centre: [-0.24233, -0.20012, 0.56858], radius: 0.3736}
  lbr_link_0:  # 4038 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 12.008 l, the mesh encloses 5.868 l
    - {centre: [-0.00015, 0.00015, 0.04739], radius: 0.14207}
  lbr_link_1:  # 7350 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 4.901 l, the mesh encloses 2.693 l
    - {centre: [0, -0.03788, 0.19358], radius: 0.07762}
    - {centre: [0.0021, -0.03463, 0.15718], radius: 0.0858}
    - {centre: [-0.00119, -0.04156, 0.0746], radius: 0.0678}
    - {centre: [0.00005, -0.00038, 0.03338], radius: 0.07227}
  lbr_link_2:  # 13996 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 5.520 l, the mesh encloses 3.198 l
    - {centre: [-0.00004, 0.01052, 0.18729], radius: 0.07439}
    - {centre: [0.00133, 0.03331, 0.11677], radius: 0.07955}
    - {centre: [0.00026, 0.04513, 0.04071], radius: 0.08353}
    - {centre: [0.00006, 0.04994, -0.00097], radius: 0.07875}
  lbr_link_3:  # 7350 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 4.916 l, the mesh encloses 2.693 l
    - {centre: [-0.00005, 0.00038, 0.03338], radius: 0.07227}
    - {centre: [0.00106, 0.04227, 0.0745], radius: 0.06803}
    - {centre: [0.00218, 0.03438, 0.15694], radius: 0.08581}
    - {centre: [-0.00005, 0.03797, 0.19354], radius: 0.07763}
  lbr_link_4:  # 13996 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 5.528 l, the mesh encloses 3.198 l
    - {centre: [-0.00006, -0.04994, -0.00097], radius: 0.07875}
    - {centre: [-0.00026, -0.04513, 0.04071], radius: 0.08353}
    - {centre: [-0.00133, -0.03331, 0.11677], radius: 0.07955}
    - {centre: [0.00004, -0.01052, 0.18729], radius: 0.07439}
  lbr_link_5:  # 8346 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 3.038 l, the mesh encloses 1.212 l
    - {centre: [0.00004, -0.06466, 0.19251], radius: 0.05159}
    - {centre: [-0.00018, -0.0716, 0.15752], radius: 0.05889}
    - {centre: [-0.00006, -0.06319, 0.08632], radius: 0.05209}
    - {centre: [0.00032, -0.01629, 0.04157], radius: 0.06778}
    - {centre: [-0.0001, -0.00004, 0.01917], radius: 0.06873}
  lbr_link_6:  # 13770 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 3.199 l, the mesh encloses 1.907 l
    - {centre: [-0.00238, 0.06466, 0.03527], radius: 0.07831}
    - {centre: [0.0015, 0.06382, -0.02172], radius: 0.08087}
  lbr_link_7:  # 4174 triangles; 100.00% of 20000 surface points inside, 100.00% within 5 mm; spheres 0.573 l, the mesh encloses 0.206 l
    - {centre: [0.00006, -0.00001, 0.00253], radius: 0.05154}
self_collision:
  exclude:  # links on one body or joined by one joint are never paired; these: touching at home (0), touching in >= 95% of 1000 random configurations (0)
    []
