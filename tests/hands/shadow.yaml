# Shadow Dexterous Hand (right), kinematics only, the URDF beside it (Apache-2.0, LICENSE.shadow_hand).
# Thumb and little finger have 5 joints; the wrist (WRJ1, WRJ2) is outside every chain and locked.
name: shadow_right
length_unit: m
angle_unit: rad
fingers:
  - role: thumb
    model: {file: shadow_hand_right.urdf, base_frame: palm, tip_frame: thtip}
  - role: index
    model: {file: shadow_hand_right.urdf, base_frame: palm, tip_frame: fftip}
  - role: middle
    model: {file: shadow_hand_right.urdf, base_frame: palm, tip_frame: mftip}
  - role: ring
    model: {file: shadow_hand_right.urdf, base_frame: palm, tip_frame: rftip}
  - role: little
    model: {file: shadow_hand_right.urdf, base_frame: palm, tip_frame: lftip}
