# Written by `hhm hand init` from g1_29dof_with_hand_rev_1_0.urdf; lengths m, angles rad.
# Chains run from 'right_hand_palm_link' to each tip; the hand frame is that frame (root:
# identity). The comments below are derived, not read: edit the keys, not them.
name: g1_dex3_right
length_unit: m
angle_unit: rad
fingers:
# thumb: 3 independent joints
#   tip_offset: 'right_hand_thumb_2_link' sits on its joint, so the tip is the point of its visual mesh farthest from the joint
#   right_hand_thumb_0_joint [-60.00, 60.00] deg
#   right_hand_thumb_1_joint [-60.00, 35.00] deg
#   right_hand_thumb_2_joint [-100.00, 0.00] deg
#   {G} x in the hand frame: (+0.9985, +0.0536, -0.0112)
#   {G} y in the hand frame: (-0.0100, -0.0226, -0.9997)
#   {G} z in the hand frame: (-0.0538, +0.9983, -0.0220)
#   right_hand_thumb_0_joint: +1 rad at mid-range moves the tip (-2.5, +51.7, +1.3) mm along {G} (x, y, z)
#   right_hand_thumb_1_joint: +1 rad at mid-range moves the tip (-69.5, -0.5, +57.4) mm along {G} (x, y, z)
#   right_hand_thumb_2_joint: +1 rad at mid-range moves the tip (-25.3, -0.7, +45.5) mm along {G} (x, y, z)
- role: thumb
  model:
    package: example-robot-data
    path: robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf
    base_frame: right_hand_palm_link
    tip_frame: right_hand_thumb_2_link
    tip_offset:
    - -0.00381
    - 0.051919
    - -0.002577
# index: 2 independent joints
#   tip_offset: 'right_hand_index_1_link' sits on its joint, so the tip is the point of its visual mesh farthest from the joint
#   right_hand_index_0_joint [0.00, 90.00] deg
#   right_hand_index_1_joint [0.00, 100.00] deg
#   {G} x in the hand frame: (+0.0384, +0.9990, +0.0214)
#   {G} y in the hand frame: (-0.0271, -0.0203, +0.9994)
#   {G} z in the hand frame: (+0.9989, -0.0389, +0.0263)
#   right_hand_index_0_joint: +1 rad at mid-range moves the tip (+27.7, +1.7, -85.8) mm along {G} (x, y, z)
#   right_hand_index_1_joint: +1 rad at mid-range moves the tip (-3.2, +1.4, -51.9) mm along {G} (x, y, z)
- role: index
  model:
    package: example-robot-data
    path: robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf
    base_frame: right_hand_palm_link
    tip_frame: right_hand_index_1_link
    tip_offset:
    - 0.051919
    - -0.00381
    - 0.002577
# middle: 2 independent joints
#   tip_offset: 'right_hand_middle_1_link' sits on its joint, so the tip is the point of its visual mesh farthest from the joint
#   right_hand_middle_0_joint [0.00, 90.00] deg
#   right_hand_middle_1_joint [0.00, 100.00] deg
#   {G} x in the hand frame: (+0.0384, +0.9990, +0.0214)
#   {G} y in the hand frame: (-0.0271, -0.0203, +0.9994)
#   {G} z in the hand frame: (+0.9989, -0.0389, +0.0263)
#   right_hand_middle_0_joint: +1 rad at mid-range moves the tip (+27.7, +1.7, -85.8) mm along {G} (x, y, z)
#   right_hand_middle_1_joint: +1 rad at mid-range moves the tip (-3.2, +1.4, -51.9) mm along {G} (x, y, z)
- role: middle
  model:
    package: example-robot-data
    path: robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf
    base_frame: right_hand_palm_link
    tip_frame: right_hand_middle_1_link
    tip_offset:
    - 0.051919
    - -0.00381
    - 0.002577
