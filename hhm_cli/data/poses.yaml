# The paper's gestures (Fig. 8) and grasps (Fig. 9) as master poses of the paradigmatic hand,
# degrees, joint order q1..q4 per finger (joints not listed: 0; thumb default -90, 0, 0, 0).
# The paper gives pictures, not angles: these are hand-set to look like them.
angle_unit: deg
poses:
  index_pointing: {kind: gesture, thumb: [-130, 60, 40, 30], middle: [0, 80, 100, 60], ring: [0, 80, 100, 60], little: [0, 80, 100, 60]}
  ok: {kind: gesture, thumb: [-165.579, 96.702, 67.512, 0], index: [0, 36.318, 77.856, 69.3]}
  v_victory: {kind: gesture, thumb: [-140, 70, 40, 20], index: [-10, 0, 0, 0], middle: [10, 0, 0, 0], ring: [0, 80, 100, 60], little: [0, 80, 100, 60]}
  thumbs_up: {kind: gesture, thumb: [-60, 0, 0, 0], index: [0, 85, 110, 70], middle: [0, 85, 110, 70], ring: [0, 85, 110, 70], little: [0, 85, 110, 70]}
  large_ball: {kind: grasp, thumb: [-150, 50, 20, 10], index: [0, 30, 30, 20], middle: [0, 30, 30, 20], ring: [0, 30, 30, 20], little: [0, 30, 30, 20]}
  large_cylinder: {kind: grasp, thumb: [-160, 60, 20, 10], index: [0, 50, 50, 30], middle: [0, 50, 50, 30], ring: [0, 50, 50, 30], little: [0, 50, 50, 30]}
  pencil: {kind: grasp, thumb: [-150, 100, 55, 0], index: [0, 35, 70, 60], middle: [0, 30, 85, 45], ring: [0, 60, 80, 40], little: [0, 60, 80, 40]}
  thin_cylinder: {kind: grasp, thumb: [-170, 80, 50, 30], index: [0, 70, 90, 50], middle: [0, 70, 90, 50], ring: [0, 70, 90, 50], little: [0, 70, 90, 50]}
