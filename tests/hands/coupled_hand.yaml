# A small coupled test hand (tests/hands/coupled_hand.urdf): thumb and index, with URDF mimic
# joints, one of them a chain of two mimics. Written by hand for the tests.
name: coupled_hand
length_unit: m
fingers:
  - role: thumb
    model: {file: coupled_hand.urdf, base_frame: palm, tip_frame: thumb_tip}
  - role: index
    model: {file: coupled_hand.urdf, base_frame: palm, tip_frame: index_tip}
