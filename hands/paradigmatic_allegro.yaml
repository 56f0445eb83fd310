# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_allegro
master: paradigmatic.yaml
slave: allegro_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring}
joint_map:
  # thumb <- master thumb: fit RMS 27.68 mm, largest 111.20 mm (refitted in the band to the Cartesian targets, 3804 samples in H_s; before: 40.38 mm)
  'joint_12.0': {source: 'thumb_2', scale: 0.745417, offset: -16.1584}
  'joint_13.0': {source: 'thumb_1', scale: 0.76077, offset: 141.0307}
  'joint_14.0': {source: 'thumb_1', scale: 0.157021, offset: 80.2758}
  'joint_15.0': {source: 'thumb_3', scale: 1.08277, offset: -17.4491}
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
# Added by hand after `hhm pair init` (docs/hands.md, build and mapping): the settings the
# earlier hand-written Allegro pair used, chosen then on the 801-frame tips-to-tips motion:
# a wider band than the paper's 1.2, master workspaces sampled 15 deg beyond the limits, and
# a posture weight 30x the default. Judged on generated pinches (seeds 600-607, used for
# nothing else; docs/mapping.md): gaps at most 0.62 mm, thumb steps at most 7.3x (14.9x with
# the old hand-written thumb map; 96x at the default s = 1.2, where gaps are 0.04 mm).
build:
  granularity_mm: 1.0
  scale: 1.5
  master_limit_margin: 15
mapping:
  posture_weight: 3.0e-3
  # Added 2026-12-15: this pair's b is 1.38 for the index (the slave's thumb-index hull is
  # larger than the master's), so eq. (23) would make every master thumb-index gap 38 %
  # wider on the Allegro; 'kept' places the two targets about the mapped midpoint at the
  # master's own gap (docs/mapping.md "Separation"). hhm compare inside the index band:
  # 0.00 mm median distance error against 9.20 scaled and 8.45 for the joint map.
  separation: kept
