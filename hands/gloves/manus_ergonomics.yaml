# Manus gloves' "ergonomics" channels (20 per hand, degrees: the names the Manus SDK and its
# ROS 2 node publish) onto the paradigmatic master: master = scale * channel + offset
# (docs/keypoints.md, "From a glove's angles"). `hhm glove GLOVE.csv | hhm map -`.
#
# Fingers: a spread and three flexions each, one to one. The master's first finger joint
# turns the tip toward the little finger (-y of the hand frame) for positive angles, so a
# spread that opens the index and middle toward the thumb takes scale -1 there, and the
# ring's and little's opening away from the middle +1. Manus's "Stretch" is a flexion.
# Thumb: the paradigmatic thumb is not anatomical (its second and third axes are parallel;
# docs/hands.md), so these are the nearest joints by what they do, from the model's own
# kinematics: thumb_1 at 0 lays the thumb along the index in the palm's plane and at -90 deg
# points it away from the fingers (the spread, negated), thumb_2 lifts it toward the palm
# normal (the carpometacarpal flexion), thumb_3 and thumb_4 bend its two distal links (the
# MCP and IP flexions). Check them with `hhm view` on a recording of your own and adjust a
# scale or an offset per joint.
name: manus_ergonomics
master: paradigmatic
angle_unit: deg
joints:
  thumb_1: {channel: ThumbMCPSpread, scale: -1}
  thumb_2: {channel: ThumbMCPStretch}
  thumb_3: {channel: ThumbPIPStretch}
  thumb_4: {channel: ThumbDIPStretch}
  index_1: {channel: IndexSpread, scale: -1}
  index_2: {channel: IndexMCPStretch}
  index_3: {channel: IndexPIPStretch}
  index_4: {channel: IndexDIPStretch}
  middle_1: {channel: MiddleSpread, scale: -1}
  middle_2: {channel: MiddleMCPStretch}
  middle_3: {channel: MiddlePIPStretch}
  middle_4: {channel: MiddleDIPStretch}
  ring_1: {channel: RingSpread}
  ring_2: {channel: RingMCPStretch}
  ring_3: {channel: RingPIPStretch}
  ring_4: {channel: RingDIPStretch}
  little_1: {channel: PinkySpread}
  little_2: {channel: PinkyMCPStretch}
  little_3: {channel: PinkyPIPStretch}
  little_4: {channel: PinkyDIPStretch}
