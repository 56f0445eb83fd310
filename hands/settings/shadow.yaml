# Settings for `hhm pair init hands/paradigmatic.yaml hands/shadow_right.yaml -o
# hands/paradigmatic_shadow.yaml --settings hands/settings/shadow.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# the joint closure at posture 3e-2: worst step 14.0x, 2 of 20 above 5x, gaps
# 0.004 mm (one round: 12.4-40.6x and gaps of 4.5-14.7 mm). Those figures are the closure's
# of then; with the closure as a projection: 8.76x, 1 of 20.
# With the closure's ramp linear in f and the solver holding every joint at its limits:
# 5.19x, 1 of 20 (seed 810, LFJ5).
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

