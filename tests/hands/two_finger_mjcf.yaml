# A hand whose fingers are chains inside an MJCF model (tests only).
name: two_finger_mjcf
length_unit: m
fingers:
  - role: thumb
    model: {file: two_finger.xml, base_frame: palm, tip_frame: th_tip}
  - role: index
    model: {file: two_finger.xml, base_frame: palm, tip_frame: if_tip}
