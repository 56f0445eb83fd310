# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_shadow
master: paradigmatic.yaml
slave: shadow_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  # thumb <- master thumb: fit RMS 25.50 mm, largest 84.21 mm (refitted in the band to the Cartesian targets, 16289 samples in H_s; before: 35.17 mm)
  'THJ5': {source: 'thumb_1', scale: 0.106239, offset: 28.2032}
  'THJ4': {source: 'thumb_2', scale: 0.458586, offset: 33.7304}
  'THJ3': {source: 'thumb_1', scale: 0.379616, offset: 44.6044}
  'THJ2': {source: 'thumb_2', scale: 1.28918, offset: -127.0574}
  'THJ1': {source: 'thumb_3', scale: 0.774868, offset: 35.8055}
  # index <- master index: fit RMS 5.83 mm, largest 18.99 mm (in each finger's {G} frame, lengths per reach)
  'FFJ4': {source: 'index_1', scale: 1, offset: 0.0000}
  'FFJ3': {source: 'index_2', scale: 1, offset: 0.0000}
  'FFJ2': {source: 'index_3', scale: 1, offset: 0.0000}
  'FFJ1': {source: 'index_4', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 6.13 mm, largest 21.05 mm (in each finger's {G} frame, lengths per reach)
  'MFJ4': {source: 'middle_1', scale: 1, offset: 0.0000}
  'MFJ3': {source: 'middle_2', scale: 1, offset: 0.0000}
  'MFJ2': {source: 'middle_3', scale: 1, offset: 0.0000}
  'MFJ1': {source: 'middle_4', scale: 1, offset: 0.0000}
  # ring <- master ring: fit RMS 5.83 mm, largest 18.99 mm (in each finger's {G} frame, lengths per reach)
  'RFJ4': {source: 'ring_1', scale: -1, offset: 0.0000}
  'RFJ3': {source: 'ring_2', scale: 1, offset: 0.0000}
  'RFJ2': {source: 'ring_3', scale: 1, offset: 0.0000}
  'RFJ1': {source: 'ring_4', scale: 1, offset: 0.0000}
  # little <- master little: fit RMS 77.13 mm, largest 108.88 mm (in each finger's {G} frame, lengths per reach)
  'LFJ5': {offset: 0.0000}  # held: no master joint moves the tip alike
  'LFJ4': {source: 'little_1', scale: -1, offset: 0.0000}
  'LFJ3': {source: 'little_2', scale: 1, offset: 0.0000}
  'LFJ2': {source: 'little_3', scale: 1, offset: 0.0000}
  'LFJ1': {source: 'little_4', scale: 1, offset: 0.0000}
# Settings for `hhm pair init hands/paradigmatic.yaml hands/shadow_right.yaml -o
# hands/paradigmatic_shadow.yaml --settings hands/settings/shadow.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# the joint closure at posture 3e-2: worst step 14.0x, 2 of 20 above 5x, gaps
# 0.004 mm (one round: 12.4-40.6x and gaps of 4.5-14.7 mm). Those figures are the closure's
# of then; with the closure as a projection: 8.76x, 1 of 20.
# With the closure's ramp linear in f and the solver holding every joint at its limits:
# 5.19x, 1 of 20 (seed 810, LFJ5).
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
