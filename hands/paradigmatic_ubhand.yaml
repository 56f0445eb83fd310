# The paper's seed pair: SynGrasp paradigmatic hand (master) -> UB Hand IV (slave).
# joint_map is eq. (24) per slave joint: q_slave = scale * q_master[source] + offset.
# Fingers map by joint order (identity); the thumb is the reference code's
# slave = (m4, m1 + 90 deg, m2, m3).
name: paradigmatic_ubhand
master: paradigmatic.yaml
slave: ubhand.yaml
angle_unit: deg
fingers: {thumb: thumb, index: index, middle: middle, ring: ring, little: little}
joint_map:
  thumb_1: {source: thumb_4}
  thumb_2: {source: thumb_1, offset: 90}
  thumb_3: {source: thumb_2}
  thumb_4: {source: thumb_3}
build:
  granularity_mm: 1.0
  # s of eq. (9). The paper's 1.2 makes a band of a few mm that the authors' 801-frame
  # motion crosses in 3-4 frames (k jumps by 0.34 per frame); 1.5 spreads each transition
  # over about 30 frames. docs/mapping.md has both measured.
  scale: 1.5
  # The authors' own motion exceeds the master model's limits at its pinches (thumb q2
  # 130 deg > 120, little q3 120 deg > 110), so the master workspaces are sampled with every
  # range widened by this much; the hand file keeps the model limits.
  master_limit_margin: 15
