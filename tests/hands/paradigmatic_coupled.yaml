# Paradigmatic hand (master) -> the coupled test hand (slave: thumb and index, 2 independent
# joints each). Written by hand for the tests; the joint map is a plain guess.
name: paradigmatic_coupled
master: ../../hands/paradigmatic.yaml
slave: coupled_hand.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index}
joint_map:
  thumb_rot: {source: thumb_1, scale: -0.5}
  thumb_flex: {source: thumb_2, scale: 0.5}
  index_abd: {source: index_1}
  index_mcp: {source: index_2}
build:
  granularity_mm: 2.0
