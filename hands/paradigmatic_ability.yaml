# Paradigmatic hand (master) -> PSYONIC Ability hand, right (slave; example-robot-data,
# pip install 'hhm[allegro]'). Each Ability finger has one driver (q2 follows q1 through the
# URDF's mimic): it follows the master's MCP flexion. The thumb's rotation follows master
# thumb_1 scaled into its 120 deg range, its flexion master thumb_2. Written by hand (no
# fitted map yet: `hhm pair init` is to come).
name: paradigmatic_ability
master: paradigmatic.yaml
slave: ability_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  Right_thumb_q1: {source: thumb_1, scale: 0.6667}
  Right_thumb_q2: {source: thumb_2}
  Right_index_q1: {source: index_2}
  Right_middle_q1: {source: middle_2}
  Right_ring_q1: {source: ring_2}
  Right_pinky_q1: {source: little_2}
build:
  granularity_mm: 1.0
