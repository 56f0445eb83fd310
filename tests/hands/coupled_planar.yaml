# The planar MJCF test hand (tests/hands/coupled_planar.xml), with a joint equality.
name: coupled_planar
length_unit: m
fingers:
  - role: thumb
    model: {file: coupled_planar.xml, base_frame: palm, tip_frame: thumb_tip}
  - role: index
    model: {file: coupled_planar.xml, base_frame: palm, tip_frame: index_tip}
