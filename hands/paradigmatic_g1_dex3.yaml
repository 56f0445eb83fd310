# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_g1_dex3
master: paradigmatic.yaml
slave: g1_dex3_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle}
joint_map:
  # thumb <- master thumb: fit RMS 33.22 mm, largest 84.39 mm (refitted in the band to the Cartesian targets, 16289 samples in H_s; before: 38.24 mm)
  'right_hand_thumb_0_joint': {source: 'thumb_2', scale: 0.995019, offset: -97.5715}
  'right_hand_thumb_1_joint': {source: 'thumb_2', scale: 0.269953, offset: -8.2625}
  'right_hand_thumb_2_joint': {source: 'thumb_2', scale: -0.245661, offset: -69.1949}
  # index <- master index: fit RMS 15.89 mm, largest 31.14 mm (in each finger's {G} frame, lengths per reach)
  'right_hand_index_0_joint': {source: 'index_2', scale: 1, offset: 0.0000}
  'right_hand_index_1_joint': {source: 'index_3', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 16.74 mm, largest 32.25 mm (in each finger's {G} frame, lengths per reach)
  'right_hand_middle_0_joint': {source: 'middle_2', scale: 1, offset: 0.0000}
  'right_hand_middle_1_joint': {source: 'middle_3', scale: 1, offset: 0.0000}
# Settings for `hhm pair init hands/paradigmatic.yaml hands/g1_dex3_right.yaml -o
# hands/paradigmatic_g1_dex3.yaml --settings hands/settings/g1_dex3.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# the joint closure at posture 3e-2: worst step 9.33x, 1 of 20 above 5x, gaps
# 0.001 mm (one round, scaled separation: 8.8-10.3x, gaps up to 1.2 mm); with the closure as a
# projection and the nearest-point pull: 4.57x, 0 of 20,
# gaps 0.001 mm; with the closure's ramp linear in f and the solver holding every joint at
# its limits: 3.94x, 0 of 20. The kept separation
# was chosen on `hhm compare`'s 8000-frame tips-to-tips motion: with eq. (23)'s scaled one
# the wider band put the hybrid's median distance error inside it above the joint map's
# (index 50.5 against 26.3 mm; kept: 1.37 against 21.7).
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
  # The G1 Dex3's fingers flex in planes, so its contact sets are flat and the Cartesian
  # targets leave them; pulled onto the slave hull they stay reachable by both tips (chosen on
  # pinch seeds 400-407, judged on 410-417: docs/mapping.md, "Fitted thumb maps").
  pull_into_slave_hull: true
