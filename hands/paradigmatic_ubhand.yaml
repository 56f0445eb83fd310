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
  # s of eq. (9). The transition must carry the slave thumb up to 94 deg (thumb_1, which the
  # reference map holds at 0) from the joint map to the pinch. With the paper's 1.2 the
  # authors' 801-frame motion crosses the band in 3-4 frames (k jumps by 0.34 per frame);
  # 2.2 spreads each approach over 23-46 frames, so that no slave joint moves more than
  # 5x the master's step (4.8x measured). docs/mapping.md has the measurements.
  scale: 2.2
  # The little pair's band is wider still: a little pinch needs that thumb joint nearest its
  # 94 deg, so the thumb travels about 1 rad across this band, and with 2.2 it stepped 5.08x
  # the master's step on 2 of 120 dev pinches (seeds 6000-6119). 2.6 gives 3.58x there, and
  # the other pairs keep 2.2: s = 2.5 for every pair overlaps their bands (38 of 120 above
  # 5x). Chosen on seeds 6000-6119, 800-819 and tripods 6100-6159 (docs/mapping.md).
  scale_by_finger: {little: 2.6}
  # The authors' own motion exceeds the master model's limits at its pinches (thumb q2
  # 130 deg > 120, little q3 120 deg > 110), so the master workspaces are sampled with every
  # range widened by this much; the hand file keeps the model limits.
  master_limit_margin: 15
mapping:
  # Pulls the IK's redundant direction toward the joint map 30x harder than the default.
  # With 1e-4 the thumb's null space swings 7.2x the master step at the index pinch; with
  # 3e-3 at most 4.8x, while the pinches still close to 0.36 mm (docs/mapping.md).
  posture_weight: 3.0e-3
  # The fingers' tip frames agree between the two hands (0.00 deg where the joint map copies
  # a finger), so their orientation input is one they can meet: weighted 100x the default it
  # holds a finger's abduction where its position target lies near the abduction axis and
  # position alone leaves it free to swing (the ring abduction crossed 37 deg in one frame).
  # The thumb's frames differ by 96 deg (the reference map does not copy the thumb), so the
  # thumb keeps a light weight. Chosen on pinch seeds 800-819 and the authors' motion, with
  # two pinch rounds against the position the heavier term costs (docs/mapping.md).
  orientation_weight: 1.0e-2
  thumb_orientation_weight: 1.0e-3
  pinch_rounds: 2
  # With the heavier orientation term a solve converges linearly near its answer; stopping at
  # a 1e-8 rad step (default 1e-10) changes the output by at most 2.4e-8 rad on the
  # authors' motion and gives back most of the batch speed the term costs (docs/benchmarks.md).
  tolerance_rad: 1.0e-8
