"""The slots of the packed arrays the compiled mapping takes (:func:`hhm_cli.mapping.pipeline.pack`
and :func:`~hhm_cli.mapping.pipeline.kernel_params`), by name.

Why names: numba takes a tuple of arrays but no dataclass of them, so the kernels receive
``ints`` (int64 arrays), ``floats`` (float64 arrays) and ``params`` (scalars) as tuples; read
by bare index, adding a field meant renumbering across every function. Module-level integers
are compile-time constants to numba, so a named slot costs nothing. ``pack`` builds each
tuple in this order and checks its length against these.
"""

from __future__ import annotations

# ints
I_M_STEP_OFF = 0
"""Per master finger, its first row in the master step arrays (offsets, F + 1)."""
I_M_COL_LO = 1
"""Per master finger, its first master joint column."""
I_M_COL_HI = 2
"""Per master finger, one past its last."""
I_S_STEP_OFF = 3
"""Per slave finger, its first row in the slave step arrays (offsets, F + 1)."""
I_S_COL_LO = 4
"""Per slave finger, its first slave joint column."""
I_S_COL_HI = 5
"""Per slave finger, one past its last."""
I_S_MASTER = 6
"""Per slave finger, the index of the master finger it follows."""
I_S_PAIR = 7
"""Per slave finger, its pair's column (-1 none, -2 the thumb)."""
I_BOOK_OFF = 8
"""Per slave finger, its first codebook tip (offsets)."""
I_BOOK_Q_OFF = 9
"""Per slave finger, its first codebook value (offsets)."""
I_P_THUMB = 10
"""Per pair, the master thumb's finger index."""
I_P_FINGER = 11
"""Per pair, its master finger's index."""
I_P_KIND = 12
"""Per pair, its transition (0 radial, 1 RBF)."""
I_P_GAUGE = 13
"""Per pair, its gauge's index."""
I_P_PULL = 14
"""Per pair, its slave hull for the pull (-1 none)."""
I_G_START = 15
"""Per gauge, its cube map's cell starts."""
I_G_FACETS = 16
"""The gauges' candidate facets, cell by cell."""
I_R_OFF = 17
"""Per RBF, its first node (offsets)."""
I_H_INNER = 18
"""Per RBF pair, its inner hull's facet range."""
I_H_OUTER = 19
"""Per RBF pair, its outer hull's facet range."""
I_J_SRC = 20
"""Per slave joint, the master joint its joint map reads (eq. 24)."""
I_P_KEEP_SEPARATION = 21
"""Per pair, 1 where mapping.separation is kept."""
I_PULL_FACE_OFF = 22
"""Per pull hull, its first face (offsets)."""
I_PULL_FACES = 23
"""The pull hulls' triangles (vertex indices)."""
I_COUNT = 24

# floats
F_M_STEPS = 0
"""The master fingers' joint steps, stacked."""
F_M_COUPLE = 1
"""Their coupling rows (source, multiplier, offset)."""
F_M_TIP_LOCAL = 2
"""Per master finger, its tip in the last joint's frame."""
F_M_TIP_ROT = 3
"""Per master finger, its tip frame's rotation."""
F_S_STEPS = 4
"""The slave fingers' joint steps, stacked."""
F_S_COUPLE = 5
"""Their coupling rows."""
F_S_TIP_LOCAL = 6
"""Per slave finger, its tip in the last joint's frame."""
F_S_TIP_ROT = 7
"""Per slave finger, its tip frame's rotation."""
F_S_LO = 8
"""Slave lower limits (rad)."""
F_S_HI = 9
"""Slave upper limits (rad)."""
F_S_INV_REACH = 10
"""Per slave finger, 1 / its reach (the residual's length normalisation)."""
F_S_ORIENT = 11
"""Per slave finger, C of eqs. 18-19."""
F_BOOK_TIPS = 12
"""The codebooks' tips, stacked."""
F_BOOK_Q = 13
"""The codebooks' configurations, flat."""
F_P_SCALE = 14
"""Per pair, its hull scale s (eq. 9)."""
F_CART_LINEAR = 15
"""Per pair, the Cartesian map's linear part (eqs. 20-23)."""
F_CART_OFFSET = 16
"""Per pair, its offset."""
F_G_NORMALS = 17
"""The gauges' facet normals over their distances."""
F_G_CENTROID = 18
"""Per gauge, its centroid g."""
F_R_NODES = 19
"""The RBFs' nodes (eq. 10)."""
F_R_WEIGHTS = 20
"""Their weights."""
F_R_POLY = 21
"""Per RBF, its linear tail."""
F_H_EQ = 22
"""The RBF pairs' hull facets."""
F_J_SCALE = 23
"""Per slave joint, the joint map's scale (eq. 24)."""
F_J_OFFSET = 24
"""Its offset (rad)."""
F_M_LO = 25
"""Master lower limits (rad)."""
F_M_HI = 26
"""Master upper limits (rad)."""
F_CART_ROTATION = 27
"""Per pair, the Cartesian map's rotation."""
F_PULL_VERTICES = 28
"""The pull hulls' vertices."""
F_PULL_EQUATIONS = 29
"""The pull hulls' facets."""
F_COUNT = 30

# params
K_W_ORIENTATION = 0
"""The fingers' orientation weight."""
K_W_POSTURE = 1
"""The posture weight."""
K_MAX_ITERATIONS = 2
"""IK iterations at most."""
K_TOLERANCE = 3
"""The IK's step tolerance (rad)."""
K_STRICT = 4
"""The strict (prioritised) solver."""
K_SWITCH = 5
"""The thumb may switch pairs."""
K_SELECT_ITERATIONS = 6
"""Iterations of a multi-start probe."""
K_TRACK = 7
"""Warm-start from the previous frame (a stream)."""
K_GAUGE_CELLS = 8
"""Cells per cube face of the gauges."""
K_LIMIT_TOL = 9
"""Joint-limit tolerance (rad)."""
K_INSIDE_TOL = 10
"""Half-space test tolerance (m)."""
K_PINCH_ROUNDS = 11
"""Pinch-closing rounds."""
K_PINCH_STOP = 12
"""The pinch rounds' stop (m)."""
K_W_ORIENTATION_THUMB = 13
"""The thumb's orientation weight."""
K_JOINT_CLOSURE = 14
"""Mapping.pinch_closure: joint."""
K_COUNT = 15
