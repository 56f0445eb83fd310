# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'
# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance
# of the joint-mapped slave tip to its target, on the slave hand.
name: paradigmatic_shadow
master: paradigmatic.yaml
slave: shadow_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  # thumb <- master thumb: fit RMS 24.69 mm, largest 95.80 mm (refitted in the band to the Cartesian targets, 3869 samples in H_s; before: 44.18 mm)
  'THJ5': {source: 'thumb_1', scale: 0.122244, offset: 44.5804}
  'THJ4': {source: 'thumb_1', scale: 0.36432, offset: 103.7597}
  'THJ3': {source: 'thumb_1', scale: -0.967867, offset: -40.7716}
  'THJ2': {source: 'thumb_2', scale: 1.34624, offset: -127.9551}
  'THJ1': {source: 'thumb_3', scale: 1.50406, offset: -24.4570}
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
# Added 2026-12-15 (docs/mapping.md, "Separation"): each pair's thumb-finger gap is the
# master's, not b times it. Chosen on the authors' motion and pinch seeds 3100-3109 (worst
# step 765x -> 144x); judged on seeds 3110-3129: worst pinch step 256x -> 175x, tripod 445x
# -> 265x, worst pinch gap unchanged (0.70 mm).
mapping:
  separation: kept
