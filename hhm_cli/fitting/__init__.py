"""Hand-tracking input: master joints fitted to 3-D keypoints (MediaPipe Hands, OpenXR
``XR_EXT_hand_tracking``), before the mapping (issue 13, in progress)."""
