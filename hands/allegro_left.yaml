# Written by `hhm hand init` from allegro_left_hand.urdf; lengths m, angles rad.
# Chains run from 'palm_link' to each tip; the hand frame is that frame (root:
# identity). The comments below are derived, not read: edit the keys, not them.
name: allegro_left
length_unit: m
angle_unit: rad
fingers:
# thumb: 4 independent joints
#   joint_12.0 [15.07, 79.98] deg
#   joint_13.0 [-6.02, 66.63] deg
#   joint_14.0 [-10.83, 94.19] deg
#   joint_15.0 [-9.28, 98.49] deg
#   {G} x in the hand frame: (+0.8586, +0.1291, +0.4961)
#   {G} y in the hand frame: (-0.4246, -0.3631, +0.8293)
#   {G} z in the hand frame: (+0.2872, -0.9228, -0.2570)
#   joint_12.0: +1 rad at mid-range moves the tip (+46.8, -44.1, -86.7) mm along {G} (x, y, z)
#   joint_13.0: +1 rad at mid-range moves the tip (+27.6, -66.3, -26.1) mm along {G} (x, y, z)
#   joint_14.0: +1 rad at mid-range moves the tip (-8.4, +28.8, -81.4) mm along {G} (x, y, z)
#   joint_15.0: +1 rad at mid-range moves the tip (-20.0, +6.1, -36.7) mm along {G} (x, y, z)
- role: thumb
  model:
    package: example-robot-data
    path: robots/allegro_hand_description/urdf/allegro_left_hand.urdf
    base_frame: palm_link
    tip_frame: link_15.0_tip
# index: 4 independent joints
#   joint_0.0 [-26.93, 26.93] deg
#   joint_1.0 [-11.23, 92.25] deg
#   joint_2.0 [-9.97, 97.92] deg
#   joint_3.0 [-13.01, 92.70] deg
#   {G} x in the hand frame: (+1.0000, -0.0000, +0.0000)
#   {G} y in the hand frame: (+0.0000, +0.9962, +0.0872)
#   {G} z in the hand frame: (+0.0000, -0.0872, +0.9962)
#   joint_0.0: +1 rad at mid-range moves the tip (-0.4, +95.3, -0.0) mm along {G} (x, y, z)
#   joint_1.0: +1 rad at mid-range moves the tip (+28.8, +0.0, -95.6) mm along {G} (x, y, z)
#   joint_2.0: +1 rad at mid-range moves the tip (-11.9, +0.0, -60.2) mm along {G} (x, y, z)
#   joint_3.0: +1 rad at mid-range moves the tip (-15.3, +0.0, -21.9) mm along {G} (x, y, z)
- role: index
  model:
    package: example-robot-data
    path: robots/allegro_hand_description/urdf/allegro_left_hand.urdf
    base_frame: palm_link
    tip_frame: link_3.0_tip
# middle: 4 independent joints
#   joint_4.0 [-26.93, 26.93] deg
#   joint_5.0 [-11.23, 92.25] deg
#   joint_6.0 [-9.97, 97.92] deg
#   joint_7.0 [-13.01, 92.70] deg
#   {G} x in the hand frame: (+1.0000, +0.0000, +0.0000)
#   {G} y in the hand frame: (+0.0000, +1.0000, +0.0000)
#   {G} z in the hand frame: (+0.0000, +0.0000, +1.0000)
#   joint_4.0: +1 rad at mid-range moves the tip (-0.4, +95.3, +0.0) mm along {G} (x, y, z)
#   joint_5.0: +1 rad at mid-range moves the tip (+28.8, +0.0, -95.6) mm along {G} (x, y, z)
#   joint_6.0: +1 rad at mid-range moves the tip (-11.9, +0.0, -60.2) mm along {G} (x, y, z)
#   joint_7.0: +1 rad at mid-range moves the tip (-15.3, +0.0, -21.9) mm along {G} (x, y, z)
- role: middle
  model:
    package: example-robot-data
    path: robots/allegro_hand_description/urdf/allegro_left_hand.urdf
    base_frame: palm_link
    tip_frame: link_7.0_tip
# ring: 4 independent joints
#   joint_8.0 [-26.93, 26.93] deg
#   joint_9.0 [-11.23, 92.25] deg
#   joint_10.0 [-9.97, 97.92] deg
#   joint_11.0 [-13.01, 92.70] deg
#   {G} x in the hand frame: (+1.0000, +0.0000, +0.0000)
#   {G} y in the hand frame: (-0.0000, +0.9962, -0.0872)
#   {G} z in the hand frame: (+0.0000, +0.0872, +0.9962)
#   joint_8.0: +1 rad at mid-range moves the tip (-0.4, +95.3, +0.0) mm along {G} (x, y, z)
#   joint_9.0: +1 rad at mid-range moves the tip (+28.8, -0.0, -95.6) mm along {G} (x, y, z)
#   joint_10.0: +1 rad at mid-range moves the tip (-11.9, -0.0, -60.2) mm along {G} (x, y, z)
#   joint_11.0: +1 rad at mid-range moves the tip (-15.3, -0.0, -21.9) mm along {G} (x, y, z)
- role: ring
  model:
    package: example-robot-data
    path: robots/allegro_hand_description/urdf/allegro_left_hand.urdf
    base_frame: palm_link
    tip_frame: link_11.0_tip
