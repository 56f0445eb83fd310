# What `hhm pair init MASTER SLAVE -o PAIR.yaml` writes into a new pair when no --settings is
# given (docs/hands.md): the settings that work on a robot hand nobody tuned them for.
# `--settings paper` writes none (the paper's s = 1.2 and the model's limits).
# They are the Allegro's and the Shadow's (hands/settings/allegro.yaml, shadow.yaml; the
# G1 Dex3's add only its hull pull): the seed pair's band and weights (s = 2.2, the master
# sampled 15 deg beyond its limits, orientation 1e-2 / thumb 1e-3) with the joint closure
# at posture 3e-2, chosen on the shipped hands' pinch seeds (docs/mapping.md, "Every shipped
# slave"). Judged on three hands none of them was chosen on (dex-urdf's LEAP, Inspire and
# Ability URDFs, not shipped), on the authors' tips-to-tips motion by the slave's own FK
# (`python scripts/slave_table.py --pair PAIR`): docs/hands.md has the table.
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
