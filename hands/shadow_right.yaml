# Written by `hhm hand init` from shadow_hand_right.urdf; lengths m, angles rad.
# Chains run from 'palm' to each tip; the hand frame is that frame (root:
# identity). The comments below are derived, not read: edit the keys, not them.
name: shadow_right
length_unit: m
angle_unit: rad
fingers:
# thumb: 5 independent joints
#   THJ5 [-60.00, 60.00] deg
#   THJ4 [0.00, 70.00] deg
#   THJ3 [-12.00, 12.00] deg
#   THJ2 [-40.00, 40.00] deg
#   THJ1 [-15.00, 90.00] deg
#   {G} x in the hand frame: (-0.2142, -0.9530, +0.2142)
#   {G} y in the hand frame: (+0.6739, -0.3029, -0.6739)
#   {G} z in the hand frame: (+0.7071, +0.0000, +0.7071)
#   THJ5: +1 rad at mid-range moves the tip (-0.6, -55.3, -0.0) mm along {G} (x, y, z)
#   THJ4: +1 rad at mid-range moves the tip (+71.4, +22.7, -53.1) mm along {G} (x, y, z)
#   THJ3: +1 rad at mid-range moves the tip (+42.0, +13.3, -31.0) mm along {G} (x, y, z)
#   THJ2: +1 rad at mid-range moves the tip (+6.9, -54.1, -14.0) mm along {G} (x, y, z)
#   THJ1: +1 rad at mid-range moves the tip (-2.7, -23.6, -13.9) mm along {G} (x, y, z)
- role: thumb
  model:
    file: models/shadow/shadow_hand_right.urdf
    base_frame: palm
    tip_frame: thtip
# index: 4 independent joints
#   FFJ4 [-20.00, 20.00] deg
#   FFJ3 [-15.00, 90.00] deg
#   FFJ2 [0.00, 90.00] deg
#   FFJ1 [0.00, 90.00] deg
#   {G} x in the hand frame: (+0.0000, -1.0000, +0.0000)
#   {G} y in the hand frame: (+1.0000, +0.0000, -0.0000)
#   {G} z in the hand frame: (+0.0000, +0.0000, +1.0000)
#   FFJ4: +1 rad at mid-range moves the tip (+0.0, -23.1, -0.1) mm along {G} (x, y, z)
#   FFJ3: +1 rad at mid-range moves the tip (+22.5, +0.0, -73.0) mm along {G} (x, y, z)
#   FFJ2: +1 rad at mid-range moves the tip (-12.9, +0.0, -45.3) mm along {G} (x, y, z)
#   FFJ1: +1 rad at mid-range moves the tip (-16.0, +0.0, -20.5) mm along {G} (x, y, z)
- role: index
  model:
    file: models/shadow/shadow_hand_right.urdf
    base_frame: palm
    tip_frame: fftip
# middle: 4 independent joints
#   MFJ4 [-20.00, 20.00] deg
#   MFJ3 [-15.00, 90.00] deg
#   MFJ2 [0.00, 90.00] deg
#   MFJ1 [0.00, 90.00] deg
#   {G} x in the hand frame: (+0.0000, -1.0000, +0.0000)
#   {G} y in the hand frame: (+1.0000, +0.0000, -0.0000)
#   {G} z in the hand frame: (+0.0000, +0.0000, +1.0000)
#   MFJ4: +1 rad at mid-range moves the tip (+0.0, -23.1, -0.1) mm along {G} (x, y, z)
#   MFJ3: +1 rad at mid-range moves the tip (+22.5, +0.0, -73.0) mm along {G} (x, y, z)
#   MFJ2: +1 rad at mid-range moves the tip (-12.9, +0.0, -45.3) mm along {G} (x, y, z)
#   MFJ1: +1 rad at mid-range moves the tip (-16.0, +0.0, -20.5) mm along {G} (x, y, z)
- role: middle
  model:
    file: models/shadow/shadow_hand_right.urdf
    base_frame: palm
    tip_frame: mftip
# ring: 4 independent joints
#   RFJ4 [-20.00, 20.00] deg
#   RFJ3 [-15.00, 90.00] deg
#   RFJ2 [0.00, 90.00] deg
#   RFJ1 [0.00, 90.00] deg
#   {G} x in the hand frame: (+0.0000, -1.0000, +0.0000)
#   {G} y in the hand frame: (+1.0000, +0.0000, -0.0000)
#   {G} z in the hand frame: (+0.0000, +0.0000, +1.0000)
#   RFJ4: +1 rad at mid-range moves the tip (+0.0, +23.1, -0.1) mm along {G} (x, y, z)
#   RFJ3: +1 rad at mid-range moves the tip (+22.5, +0.0, -73.0) mm along {G} (x, y, z)
#   RFJ2: +1 rad at mid-range moves the tip (-12.9, +0.0, -45.3) mm along {G} (x, y, z)
#   RFJ1: +1 rad at mid-range moves the tip (-16.0, +0.0, -20.5) mm along {G} (x, y, z)
- role: ring
  model:
    file: models/shadow/shadow_hand_right.urdf
    base_frame: palm
    tip_frame: rftip
# little: 5 independent joints
#   LFJ5 [0.00, 45.00] deg
#   LFJ4 [-20.00, 20.00] deg
#   LFJ3 [-15.00, 90.00] deg
#   LFJ2 [0.00, 90.00] deg
#   LFJ1 [0.00, 90.00] deg
#   {G} x in the hand frame: (+0.2870, -0.9579, +0.0000)
#   {G} y in the hand frame: (+0.9579, +0.2870, +0.0000)
#   {G} z in the hand frame: (-0.0000, +0.0000, +1.0000)
#   LFJ5: +1 rad at mid-range moves the tip (+38.6, +62.7, -49.8) mm along {G} (x, y, z)
#   LFJ4: +1 rad at mid-range moves the tip (-0.7, +23.1, +0.7) mm along {G} (x, y, z)
#   LFJ3: +1 rad at mid-range moves the tip (+5.8, +2.9, -76.1) mm along {G} (x, y, z)
#   LFJ2: +1 rad at mid-range moves the tip (-22.6, +0.8, -41.3) mm along {G} (x, y, z)
#   LFJ1: +1 rad at mid-range moves the tip (-20.1, +0.0, -16.5) mm along {G} (x, y, z)
- role: little
  model:
    file: models/shadow/shadow_hand_right.urdf
    base_frame: palm
    tip_frame: lftip
  # Added by hand after `hhm hand init` (docs/hands.md, planes): the derived {G} of the little
  # finger leans 73 deg sideways, because its palm-arch joint LFJ5 (0-45 deg) moves the tip
  # sideways between home and mid-range; these are the ring finger's derived axes.
  planes: {frontal_normal: [0, -1, 0], sagittal_normal: [1, 0, 0]}
