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
  scale: 1.2
