# The "paradigmatic hand" of SynGrasp (Malvezzi et al., paper ref. [23]), as re-oriented by
# Meattini et al. for the hybrid mapping; numbers from ../shared/reference/KINEMATICS.md.
# Hand frame: z along the fingers, +y toward the thumb, +x the palm normal.
# Joint rows: [alpha, a, d, lower, upper], standard DH T = Rz(q) Tz(d) Tx(a) Rx(alpha).
# person_limits: per joint [lower, upper], the range a tracked person's keypoints may be fitted
# in (hhm fit / hhm map --input keypoints; docs/keypoints.md), and which the builds' master
# workspaces sample. The limits above are the model's. Fingers: the active ranges of a real
# hand (American Academy of Orthopaedic Surgeons, "Joint Motion: Method of Measuring and
# Recording", 1965: MCP spread 25 deg, flexion 90 deg with 15 of hyperextension, PIP 110 and
# DIP 85 with 10 each, as trackers report them), within the model's limits widened by 15 deg.
# Thumb: this model's thumb is not anatomical (its second and third axes are parallel), so
# its ranges are the model's widened by 15 deg at either end, and its first joint to +30 deg:
# the smallest that brings the fitted thumb within the person's gap + 5 mm of every finger
# tip the person touches in the glove recording (docs/keypoints.md).
name: paradigmatic
description: SynGrasp paradigmatic hand (master), 5 fingers x 4 joints
length_unit: mm
angle_unit: deg
fingers:
  - role: thumb
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, 37, 25]}
      joints:
        - [90, 0, 0, -180, 0]
        - [0, 35, 0, 0, 120]
        - [-90, 30, 0, 0, 90]
        - [0, 20, 0, 0, 70]
    person_limits: [[-195, 30], [0, 135], [-15, 105], [-15, 85]]
  - role: index
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, 24, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 37, 0, 0, 85]
        - [0, 30, 0, 0, 110]
        - [-90, 15, 0, 0, 70]
    person_limits: [[-25, 25], [-15, 90], [-10, 110], [-10, 85]]
  - role: middle
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, 8, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 40, 0, 0, 85]
        - [0, 35, 0, 0, 110]
        - [-90, 17, 0, 0, 70]
    person_limits: [[-25, 25], [-15, 90], [-10, 110], [-10, 85]]
  - role: ring
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, -8, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 37, 0, 0, 85]
        - [0, 30, 0, 0, 110]
        - [-90, 15, 0, 0, 70]
    person_limits: [[-25, 25], [-15, 90], [-10, 110], [-10, 85]]
  - role: little
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, -24, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 27, 0, 0, 85]
        - [0, 25, 0, 0, 110]
        - [-90, 10, 0, 0, 70]
    person_limits: [[-25, 25], [-15, 90], [-10, 110], [-10, 85]]
