"""Hand descriptions and their kinematics: hand files, forward kinematics and IK, pair files
and the joint map of eq. (24), the first stages of the paper's Fig. 3."""
