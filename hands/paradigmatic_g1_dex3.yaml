# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_g1_dex3
master: paradigmatic.yaml
slave: g1_dex3_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle}
joint_map:
  # thumb <- master thumb: fit RMS 29.08 mm, largest 56.73 mm (refitted in the band to the Cartesian targets, 3274 samples in H_s; before: 41.14 mm)
  'right_hand_thumb_0_joint': {source: 'thumb_2', scale: 0.514188, offset: -51.9977}
  'right_hand_thumb_1_joint': {source: 'thumb_3', scale: 0.219011, offset: -11.8916}
  'right_hand_thumb_2_joint': {source: 'thumb_3', scale: -0.454825, offset: -51.3581}
  # index <- master index: fit RMS 15.89 mm, largest 31.14 mm (in each finger's {G} frame, lengths per reach)
  'right_hand_index_0_joint': {source: 'index_2', scale: 1, offset: 0.0000}
  'right_hand_index_1_joint': {source: 'index_3', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 16.74 mm, largest 32.25 mm (in each finger's {G} frame, lengths per reach)
  'right_hand_middle_0_joint': {source: 'middle_2', scale: 1, offset: 0.0000}
  'right_hand_middle_1_joint': {source: 'middle_3', scale: 1, offset: 0.0000}
# Added by hand after `hhm pair init` (docs/mapping.md, "Fitted thumb maps"): the G1 Dex3's
# fingers flex in planes, so its contact sets are flat and the Cartesian targets leave them;
# pulled onto the slave hull they stay reachable by both tips. Chosen on the generated pinches
# of seeds 400-407 (gaps up to 6.07 mm -> 0.59 mm), judged on seeds 410-417.
mapping:
  pull_into_slave_hull: true
