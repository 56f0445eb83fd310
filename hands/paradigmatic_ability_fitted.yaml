# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_ability_fitted
master: paradigmatic.yaml
slave: ability_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  # thumb <- master thumb: fit RMS 9.87 mm, largest 21.70 mm (refitted in the band to the Cartesian targets, 3804 samples in H_s; before: 32.66 mm)
  'Right_thumb_q1': {source: 'thumb_2', scale: -0.350382, offset: -48.7060}
  'Right_thumb_q2': {source: 'thumb_1', scale: 0.0338872, offset: 59.1841}
  # index <- master index: fit RMS 29.57 mm, largest 65.27 mm (in each finger's {G} frame, lengths per reach)
  'Right_index_q1': {source: 'index_2', scale: 1, offset: 0.0000}
  # middle <- master middle: fit RMS 30.51 mm, largest 67.21 mm (in each finger's {G} frame, lengths per reach)
  'Right_middle_q1': {source: 'middle_2', scale: 1, offset: 0.0000}
  # ring <- master ring: fit RMS 29.57 mm, largest 65.27 mm (in each finger's {G} frame, lengths per reach)
  'Right_ring_q1': {source: 'ring_2', scale: 1, offset: 0.0000}
  # little <- master little: fit RMS 30.15 mm, largest 66.74 mm (in each finger's {G} frame, lengths per reach)
  'Right_pinky_q1': {source: 'little_2', scale: 1, offset: 0.0000}
# Added 2026-12-15 (docs/mapping.md, "Separation"): the master margin the seed and Allegro
# pairs use, for the authors' motion's out-of-limit ring contact (35 mm open without it,
# 0.004 mm with it), and the kept separation, without which the wider index band put the
# hybrid's compare distance error above the joint map's (19.5 against 12.9 mm). Chosen on
# the authors' motion, the 8000-frame tips-to-tips motion and pinch seeds 3100-3109; judged
# on seeds 3110-3129: worst pinch gap 0.033 -> 0.017 mm, worst step 30.5x -> 23.9x.
build:
  master_limit_margin: 15
mapping:
  separation: kept
