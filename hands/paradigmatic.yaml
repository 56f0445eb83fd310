# The "paradigmatic hand" of SynGrasp (Malvezzi et al., paper ref. [23]), as re-oriented by
# Meattini et al. for the hybrid mapping; numbers from ../shared/reference/KINEMATICS.md.
# Hand frame: z along the fingers, +y toward the thumb, +x the palm normal.
# Joint rows: [alpha, a, d, lower, upper], standard DH T = Rz(q) Tz(d) Tx(a) Rx(alpha).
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
  - role: index
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, 24, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 37, 0, 0, 85]
        - [0, 30, 0, 0, 110]
        - [-90, 15, 0, 0, 70]
  - role: middle
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, 8, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 40, 0, 0, 85]
        - [0, 35, 0, 0, 110]
        - [-90, 17, 0, 0, 70]
  - role: ring
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, -8, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 37, 0, 0, 85]
        - [0, 30, 0, 0, 110]
        - [-90, 15, 0, 0, 70]
  - role: little
    dh:
      base: {rotation: [[0, 0, 1], [0, -1, 0], [1, 0, 0]], translation: [0, -24, 73]}
      joints:
        - [90, 0, 0, -15, 15]
        - [0, 27, 0, 0, 85]
        - [0, 25, 0, 0, 110]
        - [-90, 10, 0, 0, 70]
