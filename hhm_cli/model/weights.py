"""The IK's secondary weights and priority (eq. 14, footnote 2): a configuration, kept apart
from the compiled solver (:mod:`hhm_cli.model.ik`) so that reading a pair file does not load
numba."""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_ORIENTATION_WEIGHT = 1e-4
"""The orientation weight everywhere (the solver's default and the pair files')."""
DEFAULT_POSTURE_WEIGHT = 1e-4


@dataclass(frozen=True)
class IkWeights:
    """Weights of the secondary objectives, and whether position has strict priority."""

    orientation: float = DEFAULT_ORIENTATION_WEIGHT
    posture: float = DEFAULT_POSTURE_WEIGHT
    strict: bool = False
    """True: secondary objectives only in the position's null space (see the module
    docstring); False: one weighted least-squares objective (soft priority), the default here
    as in pair files (``mapping.priority``)."""
