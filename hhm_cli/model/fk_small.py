"""Tip positions of a few configurations, compiled: the online paths' small batches.

Kept apart from :mod:`hhm_cli.model.kinematics` so that importing the kinematics does not
import numba (commands that do not map, such as ``hhm hand show``, stay light).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def tip_positions_small(steps, tip_local, q, out):
    """Tip positions of ``T = A_1 Rz(q_1) ... A_n Rz(q_n) B`` by the backward recursion."""
    n = q.shape[1]
    for k in range(q.shape[0]):
        x, y, z = tip_local[0], tip_local[1], tip_local[2]
        for i in range(n - 1, -1, -1):
            c = np.cos(q[k, i])
            s = np.sin(q[k, i])
            xr = c * x - s * y
            yr = s * x + c * y
            x = steps[i, 0, 0] * xr + steps[i, 0, 1] * yr + steps[i, 0, 2] * z + steps[i, 0, 3]
            y2 = steps[i, 1, 0] * xr + steps[i, 1, 1] * yr + steps[i, 1, 2] * z + steps[i, 1, 3]
            z = steps[i, 2, 0] * xr + steps[i, 2, 1] * yr + steps[i, 2, 2] * z + steps[i, 2, 3]
            y = y2
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = z
