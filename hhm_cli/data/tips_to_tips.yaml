# The paper's Fig. 6 tips-to-tips motion (KINEMATICS.md): from rest, the thumb tip to the
# index, middle, ring and little tips in turn and back, linear in joint space between these
# key poses. Angles in rad (the values of tips_to_tips_master.csv at its key rows: KINEMATICS.md
# gives them in degrees to 0.001). Joints not listed are 0.
name: tips-to-tips
joint_order: [thumb, index, middle, ring, little]
rest: {thumb_1: -1.5707963268}
contacts:
  - pair: index
    pose: {thumb_1: -2.8898955066, thumb_2: 1.687763867, thumb_3: 1.1783122892, thumb_4: -1.12e-08, index_1: 3.6e-09, index_2: 0.6338681778, index_3: 1.3588493393, index_4: 1.2095144286}
  - pair: middle
    pose: {thumb_1: -2.6046844099, thumb_2: 1.9103312249, thumb_3: 0.782134194, thumb_4: -2.1e-09, middle_2: 0.5235987754, middle_3: 1.5707963272, middle_4: 0.7853981625}
  - pair: ring
    pose: {thumb_1: -2.4142538809, thumb_2: 2.2730946432, thumb_3: 0.4207803586, thumb_4: -1.38e-08, ring_1: -1.06e-08, ring_2: 0.5235987774, ring_3: 1.5707963215, ring_4: 0.7853981717}
  - pair: little
    pose: {thumb_1: -2.1639395946, thumb_2: 2.252284037, thumb_3: 0.9647895568, thumb_4: -2.6e-09, little_1: -0.1745329239, little_2: 0.5235987733, little_3: 2.0943951041, little_4: 0.7853981604}
