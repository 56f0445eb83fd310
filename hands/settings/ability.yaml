# Settings for `hhm pair init hands/paradigmatic.yaml hands/ability_right.yaml -o
# hands/paradigmatic_ability_fitted.yaml --settings hands/settings/ability.yaml` (docs/hands.md), written into
# the pair before its thumb is fitted to the band. Band and weights are the seed pair's
# (s = 2.2, 15 deg master margin, orientation 1e-2 / thumb 1e-3; docs/mapping.md, "The seed
# pair's settings"), chosen on the UB Hand, not on this hand. Chosen on this hand's pinch
# seeds 800-819, as the smallest worst step with every gap within 1 mm (docs/mapping.md,
# "Every shipped slave"; judged on seeds 5000-5029 and tripods 5100-5119 there):
# one pinch round at posture 2e-2: worst step 4.61x, none of 20 above 5x, gaps
# 0.64 mm (the joint closure: 12.8x, 6 above 5x, 0.004 mm; two rounds: 107-147x).
# With the rounds' ramp linear in f and the solver holding every joint at its limits:
# 2.74x, none of 20, 0.64 mm.
build:
  granularity_mm: 1.0
  scale: 2.2
  master_limit_margin: 15
mapping:
  posture_weight: 2.0e-2
  orientation_weight: 1.0e-2
  thumb_orientation_weight: 1.0e-3
  tolerance_rad: 1.0e-8
  pinch_rounds: 1
  pinch_closure: rounds
  separation: kept

