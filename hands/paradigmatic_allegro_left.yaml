# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_allegro_left
master: paradigmatic
slave: allegro_left
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring}
joint_map:
  # thumb <- master thumb: fit RMS 34.65 mm, largest 131.02 mm (refitted in the band to the Cartesian targets, 16338 samples in H_s; before: 60.01 mm)
  'joint_12.0': {source: 'thumb_3', scale: -0.136869, offset: 72.6993}
  'joint_13.0': {source: 'thumb_4', scale: -0.282265, offset: 58.8820}
  'joint_14.0': {source: 'thumb_2', scale: -0.0832633, offset: 29.8904}
  'joint_15.0': {source: 'thumb_3', scale: 0.487249, offset: 56.4386}
  # index <- master index: fit RMS 22.57 mm, largest 43.68 mm (in each finger's {G} frame, lengths per reach)
  'joint_0.0': {source: 'index_1', scale: -1, offset: 0.0000}
  'joint_1.0': {source: 'index_2', scale: 1, offset: 0.0000}
  'joint_2.0': {source: 'index_3', scale: 1, offset: 0.0000}
  'joint_3.0': {source: 'index_4', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 24.12 mm, largest 44.25 mm (in each finger's {G} frame, lengths per reach)
  'joint_4.0': {source: 'middle_1', scale: -1, offset: 0.0000}
  'joint_5.0': {source: 'middle_2', scale: 1, offset: 0.0000}
  'joint_6.0': {source: 'middle_3', scale: 1, offset: 0.0000}
  'joint_7.0': {source: 'middle_4', scale: 1, offset: 0.0000}
  # ring <- master ring: fit RMS 22.57 mm, largest 43.68 mm (in each finger's {G} frame, lengths per reach)
  'joint_8.0': {source: 'ring_1', scale: -1, offset: 0.0000}
  'joint_9.0': {source: 'ring_2', scale: 1, offset: 0.0000}
  'joint_10.0': {source: 'ring_3', scale: 1, offset: 0.0000}
  'joint_11.0': {source: 'ring_4', scale: 1, offset: 0.0000}
# Settings for `hhm pair init hands/paradigmatic.yaml hands/allegro_right.yaml -o
# hands/paradigmatic_allegro.yaml --settings hands/settings/allegro.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# the joint closure at posture 3e-2: worst step 2.36x, none of 20 above 5x, gaps
# 0.004 mm (two rounds at posture 3e-3: 3.88x, 0.004 mm); with the closure as a projection:
# 2.36x, none of 20, 0.004 mm.
# With the closure's ramp linear in f and the solver holding every joint at its limits:
# 2.38x, none of 20, 0.004 mm.
build:
  granularity_mm: 1.0
  scale: 2.2
  master_limit_margin: 15
mapping:
  posture_weight: 3.0e-2
  orientation_weight: 1.0e-2
  thumb_orientation_weight: 1.0e-3
  tolerance_rad: 1.0e-8
  pinch_rounds: 0
  pinch_closure: joint
  separation: kept
