# Written by `hhm hand init` from alex_psyonic_hands.urdf; lengths m, angles rad.
# Chains run from 'RightGripperYawLink' to each tip; the hand frame is that frame (root:
# identity). The comments below are derived, not read: edit the keys, not them.
name: ability_right
length_unit: m
angle_unit: rad
fingers:
# thumb: 2 independent joints
#   Right_thumb_q1 [-120.00, 0.00] deg
#   Right_thumb_q2 [0.00, 120.00] deg
#   {G} x in the hand frame: (-0.4384, +0.5179, -0.7346)
#   {G} y in the hand frame: (+0.2802, +0.8553, +0.4358)
#   {G} z in the hand frame: (+0.8540, -0.0148, -0.5201)
#   Right_thumb_q1: +1 rad at mid-range moves the tip (-15.3, +6.2, +33.0) mm along {G} (x, y, z)
#   Right_thumb_q2: +1 rad at mid-range moves the tip (-7.7, -47.9, -33.7) mm along {G} (x, y, z)
- role: thumb
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: RightGripperYawLink
    tip_frame: Right_thumb_anchor
# index: 1 independent joints
#   Right_index_q1 [0.00, 104.74] deg
#   Right_index_q2 = +1.05851 * Right_index_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (-0.1196, +0.9927, +0.0184)
#   {G} y in the hand frame: (+0.9925, +0.1191, +0.0273)
#   {G} z in the hand frame: (+0.0249, +0.0215, -0.9995)
#   Right_index_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: index
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: RightGripperYawLink
    tip_frame: Right_index_anchor
    couplings:
      Right_index_q2:
        joint: Right_index_q1
        multiplier: 1.05851325
        offset: 0.72349796
# middle: 1 independent joints
#   Right_middle_q1 [0.00, 104.74] deg
#   Right_middle_q2 = +1.05851 * Right_middle_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (-0.0413, +0.9989, +0.0231)
#   {G} y in the hand frame: (+0.9991, +0.0415, -0.0123)
#   {G} z in the hand frame: (-0.0133, +0.0226, -0.9997)
#   Right_middle_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: middle
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: RightGripperYawLink
    tip_frame: Right_middle_anchor
    couplings:
      Right_middle_q2:
        joint: Right_middle_q1
        multiplier: 1.05851325
        offset: 0.72349796
# ring: 1 independent joints
#   Right_ring_q1 [0.00, 104.74] deg
#   Right_ring_q2 = +1.05851 * Right_ring_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (+0.0408, +0.9990, +0.0209)
#   {G} y in the hand frame: (+0.9979, -0.0397, -0.0506)
#   {G} z in the hand frame: (-0.0497, +0.0229, -0.9985)
#   Right_ring_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: ring
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: RightGripperYawLink
    tip_frame: Right_ring_anchor
    couplings:
      Right_ring_q2:
        joint: Right_ring_q1
        multiplier: 1.05851325
        offset: 0.72349796
# little: 1 independent joints
#   Right_pinky_q1 [0.00, 104.74] deg
#   Right_pinky_q2 = +1.05851 * Right_pinky_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (+0.1047, +0.9943, +0.0179)
#   {G} y in the hand frame: (+0.9938, -0.1040, -0.0385)
#   {G} z in the hand frame: (-0.0365, +0.0219, -0.9991)
#   Right_pinky_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: little
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: RightGripperYawLink
    tip_frame: Right_pinky_anchor
    couplings:
      Right_pinky_q2:
        joint: Right_pinky_q1
        multiplier: 1.05851325
        offset: 0.72349796
