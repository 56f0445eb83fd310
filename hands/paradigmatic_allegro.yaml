# Paradigmatic hand (master) -> Allegro right hand (slave, 4 fingers: no little finger).
# Needs the Allegro model: pip install 'hhm[allegro]' (example-robot-data).
# Fingers map by joint order (abduction, then three flexions), except that Allegro's
# abduction turns the other way: +1 rad moves the tip to {G} -y on the master and +y on the
# Allegro (hhm_cli/model/kinematics.py joint_tip_directions), so it follows with scale -1
# (by order it mirrored the master's abduction, which pair files now refuse).
# The thumb map is a starting point chosen from the motion of each joint at home (Allegro joint_12 opposes toward the palm
# like master thumb_2; joint_14/15 flex like thumb_3/4); tune it for your glove.
name: paradigmatic_allegro
master: paradigmatic.yaml
slave: allegro_right.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring}
joint_map:
  joint_0.0: {source: index_1, scale: -1}
  joint_4.0: {source: middle_1, scale: -1}
  joint_8.0: {source: ring_1, scale: -1}
  joint_12.0: {source: thumb_2, offset: 15.07}
  joint_13.0: {source: thumb_1, scale: -0.5, offset: -45}
  joint_14.0: {source: thumb_3}
  joint_15.0: {source: thumb_4}
build:
  granularity_mm: 1.0
  # A wider transition band than the paper's 1.2 for the 801/8000-frame motion, and master
  # workspaces sampled 15 deg beyond the model limits, which the test motion exceeds at its
  # contacts. With the posture weight below, the largest slave step on the 801-frame motion
  # is 6.0x the master's (48x with the default 1e-4); s = 2.2 as for the seed pair would
  # give 17x (docs/mapping.md, "Allegro").
  scale: 1.5
  master_limit_margin: 15
mapping:
  posture_weight: 3.0e-3
