# Written by `hhm hand init` from alex_psyonic_hands.urdf; lengths m, angles rad.
# Chains run from 'Right_thumb_base' to each tip; the hand frame is that frame (root:
# identity). The comments below are derived, not read: edit the keys, not them.
name: ability_right
length_unit: m
angle_unit: rad
fingers:
# thumb: 2 independent joints
#   Right_thumb_q1 [-120.00, 0.00] deg
#   Right_thumb_q2 [0.00, 120.00] deg
#   {G} x in the hand frame: (-0.3724, +0.5174, -0.7705)
#   {G} y in the hand frame: (+0.2396, +0.8556, +0.4589)
#   {G} z in the hand frame: (+0.8966, -0.0137, -0.4425)
#   Right_thumb_q1: +1 rad at mid-range moves the tip (-15.3, +6.2, +33.0) mm along {G} (x, y, z)
#   Right_thumb_q2: +1 rad at mid-range moves the tip (-7.7, -47.9, -33.7) mm along {G} (x, y, z)
- role: thumb
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: Right_thumb_base
    tip_frame: Right_thumb_anchor
# index: 1 independent joints
#   Right_index_q1 [0.00, 104.74] deg
#   Right_index_q2 = +1.05851 * Right_index_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (-0.1220, +0.9925, +0.0078)
#   {G} y in the hand frame: (+0.9861, +0.1203, +0.1149)
#   {G} z in the hand frame: (+0.1131, +0.0217, -0.9934)
#   Right_index_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: index
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: Right_thumb_base
    tip_frame: Right_index_anchor
    couplings:
      Right_index_q2:
        joint: Right_index_q1
        multiplier: 1.05851325
        offset: 0.72349796
# middle: 1 independent joints
#   Right_middle_q1 [0.00, 104.74] deg
#   Right_middle_q2 = +1.05851 * Right_middle_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (-0.0444, +0.9988, +0.0194)
#   {G} y in the hand frame: (+0.9962, +0.0428, +0.0760)
#   {G} z in the hand frame: (+0.0751, +0.0227, -0.9969)
#   Right_middle_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: middle
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: Right_thumb_base
    tip_frame: Right_middle_anchor
    couplings:
      Right_middle_q2:
        joint: Right_middle_q1
        multiplier: 1.05851325
        offset: 0.72349796
# ring: 1 independent joints
#   Right_ring_q1 [0.00, 104.74] deg
#   Right_ring_q2 = +1.05851 * Right_ring_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (+0.0375, +0.9990, +0.0244)
#   {G} y in the hand frame: (+0.9985, -0.0384, +0.0378)
#   {G} z in the hand frame: (+0.0387, +0.0229, -0.9990)
#   Right_ring_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: ring
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: Right_thumb_base
    tip_frame: Right_ring_anchor
    couplings:
      Right_ring_q2:
        joint: Right_ring_q1
        multiplier: 1.05851325
        offset: 0.72349796
# little: 1 independent joints
#   Right_pinky_q1 [0.00, 104.74] deg
#   Right_pinky_q2 = +1.05851 * Right_pinky_q1 +41.4534 deg (coupled)
#   {G} x in the hand frame: (+0.1015, +0.9945, +0.0271)
#   {G} y in the hand frame: (+0.9935, -0.1028, +0.0494)
#   {G} z in the hand frame: (+0.0519, +0.0219, -0.9984)
#   Right_pinky_q1: +1 rad at mid-range moves the tip (-7.0, +0.2, -84.4) mm along {G} (x, y, z)
- role: little
  model:
    package: example-robot-data
    path: robots/alex_description/urdf/alex_psyonic_hands.urdf
    base_frame: Right_thumb_base
    tip_frame: Right_pinky_anchor
    couplings:
      Right_pinky_q2:
        joint: Right_pinky_q1
        multiplier: 1.05851325
        offset: 0.72349796
