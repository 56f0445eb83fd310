"""The online mapping: transition gains, Cartesian targets and the IK blend (eqs. 11-19, 22-25)."""
