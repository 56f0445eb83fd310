# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_ability_fitted
master: paradigmatic.yaml
slave: ability_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  # thumb <- master thumb: fit RMS 26.55 mm, largest 91.33 mm (refitted in the band to the Cartesian targets, 16289 samples in H_s; before: 36.85 mm)
  'Right_thumb_q1': {source: 'thumb_2', scale: -0.470535, offset: -39.8398}
  'Right_thumb_q2': {source: 'thumb_3', scale: 0.25179, offset: 35.2565}
  # index <- master index: fit RMS 29.57 mm, largest 65.27 mm (in each finger's {G} frame, lengths per reach)
  'Right_index_q1': {source: 'index_2', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 30.51 mm, largest 67.21 mm (in each finger's {G} frame, lengths per reach)
  'Right_middle_q1': {source: 'middle_2', scale: 1, offset: 0.0000}
  # ring <- master ring: fit RMS 29.57 mm, largest 65.27 mm (in each finger's {G} frame, lengths per reach)
  'Right_ring_q1': {source: 'ring_2', scale: 1, offset: 0.0000}
  # little <- master little: fit RMS 30.15 mm, largest 66.74 mm (in each finger's {G} frame, lengths per reach)
  'Right_pinky_q1': {source: 'little_2', scale: 1, offset: 0.0000}
# Settings for `hhm pair init hands/paradigmatic.yaml hands/ability_right.yaml -o
# hands/paradigmatic_ability_fitted.yaml --settings hands/settings/ability.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# one pinch round at posture 2e-2: worst step 4.61x, none of 20 above 5x, gaps
# 0.64 mm (the joint closure: 12.8x, 6 above 5x, 0.004 mm; two rounds: 107-147x).
# With the rounds' ramp linear in f and the solver holding every joint at its limits:
# 2.74x, none of 20, 0.64 mm.
build:
  granularity_mm: 1.0
  scale: 2.2
  master_limit_margin: 15
mapping:
  posture_weight: 2.0e-2
  orientation_weight: 1.0e-2
  thumb_orientation_weight: 1.0e-3
  tolerance_rad: 1.0e-8
  pinch_rounds: 1
  pinch_closure: rounds
  separation: kept
