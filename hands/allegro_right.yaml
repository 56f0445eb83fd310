# Wonik Allegro Hand (right), 4 fingers x 4 joints, from the example-robot-data distribution
# (pip install 'hhm[allegro]'). Allegro has no little finger: a pair maps four master fingers.
name: allegro_right
length_unit: m
angle_unit: rad
fingers:
  - role: thumb
    model:
      package: example-robot-data
      path: robots/allegro_hand_description/urdf/allegro_right_hand.urdf
      base_frame: palm_link
      tip_frame: link_15.0_tip
  - role: index
    model:
      package: example-robot-data
      path: robots/allegro_hand_description/urdf/allegro_right_hand.urdf
      base_frame: palm_link
      tip_frame: link_3.0_tip
  - role: middle
    model:
      package: example-robot-data
      path: robots/allegro_hand_description/urdf/allegro_right_hand.urdf
      base_frame: palm_link
      tip_frame: link_7.0_tip
  - role: ring
    model:
      package: example-robot-data
      path: robots/allegro_hand_description/urdf/allegro_right_hand.urdf
      base_frame: palm_link
      tip_frame: link_11.0_tip
