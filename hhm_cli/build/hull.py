"""Thumb-finger convex hulls and the joint-Cartesian transition (paper eqs. 7-11, 17).

- :func:`convex_hull` — the hull ``H`` of the contact point cloud ``P`` (eq. 7, qhull via
  scipy) with its facet equations;
- :func:`grid_interior` — the centroid ``g`` as the mean of the grid points inside H
  (eq. 8);
- :func:`scaled_hull` — ``H_s = s (h - g) + g`` (eq. 9);
- :class:`RbfTransition` — the transition ``f`` (eq. 10) as the paper computes it: a linear
  radial-basis-function interpolant (``phi(r) = r`` plus a linear polynomial tail, paper ref.
  [22]) with value 1 at the vertices of H and 0 at the vertices of H_s; evaluated as 1 inside
  H, 0 outside H_s and the RBF clipped to [0, 1] in between;
- :class:`RadialTransition` — the same nodes "linearly interpolated" literally: along every
  ray from g, f falls linearly from 1 on the boundary of H to 0 on the boundary of H_s. It is
  continuous everywhere, which the RBF is not (it overshoots between the vertices: values up to
  2 on the facets of H_s, see docs/build.md), so it is the default transition;
- :func:`sigmoid_gain` — ``k = (1 - cos(pi f_TI)) / 2`` (eq. 17); ``f_TI = min(f_T, f_I)``
  (eq. 11) is taken by the mapper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.distance import cdist

from hhm_cli.errors import BuildError

INSIDE_TOL_M = 1e-12
"""Tolerance of the half-space tests (metres), far below any voxel."""
INTERIOR_CHUNK = 2_000_000
"""Grid lines times hull facets evaluated at once by :func:`grid_interior` (floats: about
16 MB an array)."""


@dataclass(frozen=True)
class Hull:
    """A convex polytope: vertices, triangular faces and outward facet equations.

    ``equations[i] = (n_x, n_y, n_z, c)`` with unit outward normal n: a point x is inside when
    ``n . x + c <= 0`` for every facet.
    """

    vertices_m: np.ndarray
    """(V, 3)."""
    faces: np.ndarray
    """(F, 3) indices into ``vertices_m``, counter-clockwise seen from outside."""
    equations: np.ndarray
    """(F, 4)."""

    @property
    def volume_m3(self) -> float:
        """Volume by the divergence theorem over the triangulated boundary."""
        tri = self.vertices_m[self.faces]
        return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)

    def signed_distance(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) largest facet distance: <= 0 inside, > 0 outside (a lower bound of the
        Euclidean distance outside)."""
        pts = np.atleast_2d(points_m)
        return (pts @ self.equations[:, :3].T + self.equations[:, 3]).max(axis=1)

    def contains(self, points_m: np.ndarray, tol: float = INSIDE_TOL_M) -> np.ndarray:
        """(N,) True for points inside or on the hull."""
        return self.signed_distance(points_m) <= tol


def convex_hull(points_m: np.ndarray) -> Hull:
    """The convex hull of a point cloud (eq. 7).

    Raises:
        BuildError: If the points are too few or flat to span a volume.
    """
    if len(points_m) < 4:
        raise BuildError(f"{len(points_m)} points cannot span a convex hull (need 4)")
    try:
        qh = ConvexHull(points_m)
    except QhullError as exc:
        raise BuildError(f"the points span no volume ({str(exc).splitlines()[0]})") from exc
    used = qh.vertices
    remap = np.full(len(points_m), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    faces = remap[qh.simplices]
    vertices = points_m[used].astype(float)
    # qhull's simplices are not consistently oriented: orient each face along its normal.
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", normal, qh.equations[:, :3]) < 0
    faces[flip] = faces[flip][:, [0, 2, 1]]
    return Hull(vertices_m=vertices, faces=faces, equations=qh.equations.copy())


@dataclass(frozen=True)
class GridInterior:
    """The grid points inside a hull (``D_MH = D ∩ B_MH``): how many, and their mean."""

    count: int
    """n_V of eq. (8)."""
    centroid_m: np.ndarray
    """g of eq. (8)."""


def grid_interior(hull: Hull, origin_m: np.ndarray, granularity_m: float) -> GridInterior:
    """Count and mean of the grid points ``origin + d * ijk`` inside or on ``hull`` (eq. 8).

    Exact and fast: along each grid line parallel to x, a convex hull holds one interval
    ``[x_lo, x_hi]`` given in closed form by its facet inequalities; the grid points of the
    interval are an arithmetic series, whose count and sum are closed-form too.
    """
    d = granularity_m
    lo = np.floor((hull.vertices_m.min(axis=0) - origin_m) / d).astype(int)
    hi = np.ceil((hull.vertices_m.max(axis=0) - origin_m) / d).astype(int)
    ys = origin_m[1] + d * np.arange(lo[1], hi[1] + 1)
    zs = origin_m[2] + d * np.arange(lo[2], hi[2] + 1)
    yy, zz = (a.ravel() for a in np.meshgrid(ys, zs, indexing="ij"))
    cnt = np.empty(yy.size)
    i_lo = np.empty(yy.size)
    i_hi = np.empty(yy.size)
    # lines x facets floats per step: a large hand's hull (LEAP, 190 x 150 lines, thousands
    # of facets) held gigabytes at once; per line the arithmetic is the same in any chunk
    step = max(1, INTERIOR_CHUNK // len(hull.equations))
    for start in range(0, yy.size, step):
        part = slice(start, start + step)
        i_lo[part], i_hi[part], cnt[part] = _line_intervals(
            hull.equations, yy[part], zz[part], origin_m[0], d
        )
    line = cnt > 0
    total = cnt.sum()
    if total == 0:
        raise BuildError("no grid point lies inside the hull")
    i_sum = np.zeros_like(cnt)
    i_sum[line] = (i_lo[line] + i_hi[line]) * cnt[line] / 2.0
    centroid = np.array(
        [
            origin_m[0] + d * i_sum.sum() / total,
            (yy * cnt).sum() / total,
            (zz * cnt).sum() / total,
        ]
    )
    return GridInterior(count=int(total), centroid_m=centroid)


def _line_intervals(
    equations: np.ndarray, yy: np.ndarray, zz: np.ndarray, x0: float, d: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per grid line (y, z) parallel to x: the first and last grid index inside the hull and
    their count (0 where the line misses it), from the facet inequalities."""
    n = equations[:, :3]
    # facet j: n_x x <= -(n_y y + n_z z + c) =: rhs
    rhs = -(np.outer(yy, n[:, 1]) + np.outer(zz, n[:, 2]) + equations[:, 3]) + 1e-9 * d
    nx = n[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = rhs / nx
    x_hi = np.where(nx > 0, bound, np.inf).min(axis=1)
    x_lo = np.where(nx < 0, bound, -np.inf).max(axis=1)
    # facets with n_x == 0 constrain (y, z) only
    flat = np.abs(nx) <= 1e-15
    if flat.any():
        ok = (rhs[:, flat] >= 0).all(axis=1)
        x_hi = np.where(ok, x_hi, -np.inf)
    i_lo = np.ceil((x_lo - x0) / d - 1e-9)
    i_hi = np.floor((x_hi - x0) / d + 1e-9)
    line = np.isfinite(i_lo) & np.isfinite(i_hi) & (i_hi >= i_lo)
    return i_lo, i_hi, np.where(line, i_hi - i_lo + 1, 0.0)


def scaled_hull(hull: Hull, centroid_m: np.ndarray, scale: float) -> Hull:
    """``H_s = {s (h - g) + g}`` (eq. 9); facet normals unchanged, offsets moved.

    For ``y = g + (x - g) / s``: ``n.y + c <= 0  <=>  n.x + s c + (s - 1) n.g <= 0``.
    """
    vertices = scale * (hull.vertices_m - centroid_m) + centroid_m
    eq = hull.equations.copy()
    eq[:, 3] = scale * hull.equations[:, 3] + (scale - 1.0) * (hull.equations[:, :3] @ centroid_m)
    return Hull(vertices_m=vertices, faces=hull.faces.copy(), equations=eq)


SURFACE_NODES = 1000
"""Area-uniform surface points per hull surface added to the RBF's vertex nodes."""
REFINE_ROUNDS = 3
"""Rounds of node refinement after the first solve (:meth:`RbfTransition.fit`)."""
REFINE_CANDIDATES = 6000
"""Area-uniform candidate points per surface where each round measures the RBF's error."""
REFINE_ADD = 400
"""The most candidates per surface a round adds as nodes (the worst ones)."""
REFINE_TOL = 0.005
"""A candidate whose value is within this of its surface's (1 on H, 0 on H_s) is not added."""


def surface_points(hull: Hull, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) points uniform by area on the hull's surface: a facet drawn with probability
    proportional to its area, then a point uniform in it (barycentric, folded)."""
    if count <= 0:
        return np.zeros((0, 3))
    tri = hull.vertices_m[hull.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    face = rng.choice(len(tri), size=count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    fold = u + v > 1.0
    u[fold], v[fold] = 1.0 - u[fold], 1.0 - v[fold]
    a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def _rbf_solve(nodes: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights and linear tail of the linear RBF through ``(nodes, values)``."""
    m = len(nodes)
    system = np.zeros((m + 4, m + 4))
    system[:m, :m] = cdist(nodes, nodes)
    system[:m, m] = 1.0
    system[:m, m + 1 :] = nodes
    system[m, :m] = 1.0
    system[m + 1 :, :m] = nodes.T
    rhs = np.concatenate([values, np.zeros(4)])
    try:
        sol = scipy.linalg.solve(system, rhs, assume_a="sym", overwrite_a=True)
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError) as exc:
        raise BuildError(f"the RBF interpolation system is singular ({exc})") from exc
    return sol[:m], sol[m:]


def _rbf_eval(nodes, weights, poly, points) -> np.ndarray:
    """``sum_i w_i |x - n_i| + c_0 + c . x`` at each point, in blocks that bound the memory."""
    out = np.empty(len(points))
    for start in range(0, len(points), 4096):
        block = points[start : start + 4096]
        out[start : start + 4096] = cdist(block, nodes) @ weights + poly[0] + block @ poly[1:]
    return out


@dataclass(frozen=True)
class RbfTransition:
    """The transition ``f`` of eq. (10) for one thumb-finger pair of the master hand.

    ``f(x) = sum_i w_i |x - n_i| + c_0 + c_xyz . x`` interpolates ``(h_s,i, 0)`` and
    ``(h_i, 1)``; :meth:`value` adds the cases of eq. (17): 1 inside H, 0 outside H_s.
    """

    nodes_m: np.ndarray
    """(M, 3) the vertices and surface points of H_s, then those of H."""
    node_values: np.ndarray
    """(M,) 0 for H_s nodes, 1 for H nodes."""
    weights: np.ndarray
    """(M,) RBF weights w_i."""
    poly: np.ndarray
    """(4,) polynomial tail (c_0, c_x, c_y, c_z)."""
    inner: Hull
    outer: Hull

    @classmethod
    def fit(
        cls,
        inner: Hull,
        outer: Hull,
        surface_nodes: int = SURFACE_NODES,
        refine_rounds: int = REFINE_ROUNDS,
    ) -> RbfTransition:
        """Solve the RBF interpolation system ``[[Phi, P], [P^T, 0]] [w; c] = [f; 0]``.

        The nodes are the vertices of H_s (value 0) and H (value 1) and, per surface,
        ``surface_nodes`` points drawn uniformly by area (seeded): conditions (i)-(ii) after
        eq. (10) ask for f = 0 on all of the outer surface and 1 on all of the inner one, which
        vertices alone leave unmet between them (docs/build.md). Then ``refine_rounds`` times:
        the interpolant is evaluated at :data:`REFINE_CANDIDATES` further points per surface
        and the worst ones (at most :data:`REFINE_ADD` per surface, those off by more than
        :data:`REFINE_TOL`) become nodes too, and the system is solved again. Uniform nodes
        leave the largest errors where a surface folds at the hull's edges; there the added
        nodes go (``scripts/rbf_table.py`` measures the result at fresh points)."""
        rng = np.random.default_rng(0)
        outer_nodes = np.vstack([outer.vertices_m, surface_points(outer, surface_nodes, rng)])
        inner_nodes = np.vstack([inner.vertices_m, surface_points(inner, surface_nodes, rng)])
        nodes = np.vstack([outer_nodes, inner_nodes])
        values = np.concatenate([np.zeros(len(outer_nodes)), np.ones(len(inner_nodes))])
        weights, poly = _rbf_solve(nodes, values)
        if refine_rounds <= 0:
            return cls(nodes, values, weights, poly, inner, outer)
        candidates = [surface_points(outer, REFINE_CANDIDATES, rng), 0.0]
        candidates_in = [surface_points(inner, REFINE_CANDIDATES, rng), 1.0]
        for _ in range(refine_rounds):
            added = []
            for side in (candidates, candidates_in):
                points, target = side
                error = np.abs(_rbf_eval(nodes, weights, poly, points) - target)
                worst = np.argsort(-error)[:REFINE_ADD]
                worst = worst[error[worst] > REFINE_TOL]
                added.append((points[worst], np.full(len(worst), target)))
                side[0] = np.delete(points, worst, axis=0)
            if not sum(len(a[0]) for a in added):
                break
            nodes = np.vstack([nodes, *(a[0] for a in added)])
            values = np.concatenate([values, *(a[1] for a in added)])
            weights, poly = _rbf_solve(nodes, values)
        return cls(nodes, values, weights, poly, inner, outer)

    def rbf(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) the raw interpolant (no clipping, no hull cases)."""
        return _rbf_eval(self.nodes_m, self.weights, self.poly, np.atleast_2d(points_m))

    def value(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) f of eq. (10) with the cases of eq. (17): 1 in H, 0 outside H_s, else the RBF
        clipped to [0, 1]."""
        pts = np.atleast_2d(points_m)
        out = np.zeros(len(pts))
        in_outer = self.outer.contains(pts)
        in_inner = self.inner.contains(pts)
        between = in_outer & ~in_inner
        out[in_inner] = 1.0
        if between.any():
            out[between] = np.clip(self.rbf(pts[between]), 0.0, 1.0)
        return out


@dataclass(frozen=True)
class RadialTransition:
    """f of eq. (10) as exact linear interpolation between ``h`` and ``h_s = g + s (h - g)``.

    With the gauge ``sigma(x) = max_j n_j.(x - g) / r_j`` of H about g (``r_j`` the distance
    from g to facet j), ``sigma = 1`` on the boundary of H and ``s`` on that of H_s, so
    ``f = clip((s - sigma) / (s - 1), 0, 1)`` is 1 in H, 0 outside H_s, linear along each ray
    in between, and continuous (piecewise linear) everywhere.
    """

    centroid_m: np.ndarray
    gauge_normals: np.ndarray
    """(F, 3) ``n_j / r_j``."""
    scale: float

    @classmethod
    def fit(cls, inner: Hull, centroid_m: np.ndarray, scale: float) -> RadialTransition:
        dist = -(inner.equations[:, :3] @ centroid_m + inner.equations[:, 3])
        if (dist <= 0).any():
            raise BuildError("the centroid is not strictly inside the hull")
        return cls(centroid_m, inner.equations[:, :3] / dist[:, None], scale)

    def gauge(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) sigma: <= 1 in H, = s on the boundary of H_s."""
        pts = np.atleast_2d(points_m)
        return ((pts - self.centroid_m) @ self.gauge_normals.T).max(axis=1)

    def value(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) f in [0, 1] (a compiled loop: one pass over the facets per point)."""
        pts = points_m if points_m.ndim == 2 else np.atleast_2d(points_m)
        out = np.empty(len(pts))
        _radial_kernel(
            np.ascontiguousarray(pts, dtype=float),
            self.gauge_normals,
            self.centroid_m,
            self.scale,
            out,
        )
        return out


@numba.njit(cache=True)
def _radial_kernel(points, normals, centroid, scale, out):
    """``clip((s - sigma(x)) / (s - 1), 0, 1)`` per point, sigma the gauge about g."""
    for k in range(points.shape[0]):
        d0 = points[k, 0] - centroid[0]
        d1 = points[k, 1] - centroid[1]
        d2 = points[k, 2] - centroid[2]
        sigma = -np.inf
        for j in range(normals.shape[0]):
            v = normals[j, 0] * d0 + normals[j, 1] * d1 + normals[j, 2] * d2
            if v > sigma:
                sigma = v
        f = (scale - sigma) / (scale - 1.0)
        out[k] = min(1.0, max(0.0, f))


def sigmoid_gain(f_pair: np.ndarray) -> np.ndarray:
    """``k = (1 - cos(pi f)) / 2`` (eq. 17): 0 at f = 0, 1 at f = 1, zero slope at both."""
    return 0.5 * (1.0 - np.cos(np.pi * np.asarray(f_pair)))


GAUGE_CELLS = 16
"""Cells per cube face of :func:`gauge_cells` (6 x 16 x 16 directions, each about 6 deg)."""
GAUGE_SLACK = 1e-9
"""Relative margin of the facet pruning in :func:`gauge_cells`, far above the rounding of a
direction's cell (1e-16), so that the maximising facet is never pruned."""


def gauge_cells(gauge_normals: np.ndarray, cells: int = GAUGE_CELLS) -> tuple[np.ndarray, ...]:
    """Per direction cell, the facets that can maximise the gauge ``max_j a_j . d`` there.

    Why: the gauge of a hull of 600-800 facets costs a pass over all of them per point, the
    largest single cost of a mapped frame outside the IK. The gauge's maximiser depends only
    on the direction of ``d``. Directions are binned by the cube face their largest component
    points to and a ``cells x cells`` grid on that face; over one cell (a planar quad on the
    cube, which every direction of the cell's cone crosses) each ``a_j . c`` is linear, so a
    facet whose largest corner value is below another facet's smallest corner value can never
    be the maximum there and is left out. The result is exact, the same maximum as a full pass
    (``tests/test_pipeline.py`` checks it bit for bit), from a few facets per cell.

    Returns ``(start, facets)``: the candidates of cell c are ``facets[start[c]:start[c+1]]``;
    cells are numbered ``(face * cells + i) * cells + j``, faces ``2 axis + (sign < 0)``.
    """
    a = np.asarray(gauge_normals, dtype=float)
    edges = np.linspace(-1.0, 1.0, cells + 1)
    lists: list[np.ndarray] = []
    for axis in range(3):
        u_axis, v_axis = [x for x in range(3) if x != axis]
        for sign in (1.0, -1.0):
            corners = np.zeros((cells, cells, 4, 3))
            corners[..., axis] = sign
            for c, (du, dv) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
                corners[:, :, c, u_axis] = edges[du : du + cells][:, None]
                corners[:, :, c, v_axis] = edges[dv : dv + cells][None, :]
            values = corners.reshape(-1, 4, 3) @ a.T  # (cells^2, 4, F)
            low = values.min(axis=1).max(axis=1)  # a value the maximum reaches everywhere
            high = values.max(axis=1)
            slack = GAUGE_SLACK * np.abs(values).max(axis=(1, 2))
            keep = high >= (low - slack)[:, None]
            lists.extend(np.flatnonzero(row) for row in keep)
    start = np.zeros(len(lists) + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(x) for x in lists])
    return start, np.concatenate(lists).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def gauge_value(normals, start, facets, cells, d0, d1, d2):
    """``max_j a_j . d`` over the candidates of d's cell (:func:`gauge_cells`); 0 at d = 0."""
    x0, x1, x2 = abs(d0), abs(d1), abs(d2)
    if x0 >= x1 and x0 >= x2:
        axis, major, u, v = 0, d0, d1, d2
    elif x1 >= x2:
        axis, major, u, v = 1, d1, d0, d2
    else:
        axis, major, u, v = 2, d2, d0, d1
    if major == 0.0:
        return 0.0
    scale = 1.0 / abs(major)
    i = min(int((u * scale + 1.0) * 0.5 * cells), cells - 1)
    j = min(int((v * scale + 1.0) * 0.5 * cells), cells - 1)
    face = 2 * axis + (1 if major < 0.0 else 0)
    cell = (face * cells + max(i, 0)) * cells + max(j, 0)
    sigma = -np.inf
    for m in range(start[cell], start[cell + 1]):
        f = facets[m]
        val = normals[f, 0] * d0 + normals[f, 1] * d1 + normals[f, 2] * d2
        if val > sigma:
            sigma = val
    return sigma


@numba.njit(cache=True, nogil=True, _nrt=False)
def _nearest_on_triangle(p, a, b, c):
    """The point of triangle ``abc`` nearest to ``p``, as three floats, by which of its seven
    Voronoi regions (three vertices, three edges, the face) ``p`` projects into."""
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ac0, ac1, ac2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    ap0, ap1, ap2 = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    d1 = ab0 * ap0 + ab1 * ap1 + ab2 * ap2
    d2 = ac0 * ap0 + ac1 * ap1 + ac2 * ap2
    if d1 <= 0.0 and d2 <= 0.0:  # vertex a
        return a[0], a[1], a[2]
    bp0, bp1, bp2 = p[0] - b[0], p[1] - b[1], p[2] - b[2]
    d3 = ab0 * bp0 + ab1 * bp1 + ab2 * bp2
    d4 = ac0 * bp0 + ac1 * bp1 + ac2 * bp2
    if d3 >= 0.0 and d4 <= d3:  # vertex b
        return b[0], b[1], b[2]
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
        t = d1 / (d1 - d3)
        return a[0] + t * ab0, a[1] + t * ab1, a[2] + t * ab2
    cp0, cp1, cp2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    d5 = ab0 * cp0 + ab1 * cp1 + ab2 * cp2
    d6 = ac0 * cp0 + ac1 * cp1 + ac2 * cp2
    if d6 >= 0.0 and d5 <= d6:  # vertex c
        return c[0], c[1], c[2]
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
        t = d2 / (d2 - d6)
        return a[0] + t * ac0, a[1] + t * ac1, a[2] + t * ac2
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:  # edge bc
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]), b[2] + t * (c[2] - b[2])
    s = 1.0 / (va + vb + vc)  # the face
    v, w = vb * s, vc * s
    return a[0] + v * ab0 + w * ac0, a[1] + v * ab1 + w * ac1, a[2] + v * ab2 + w * ac2


@numba.njit(cache=True, nogil=True, _nrt=False)
def nearest_on_hull(vertices, faces, equations, x, out):
    """The point of the convex hull (``vertices`` (V, 3), ``faces`` (F, 3), ``equations``
    (F, 4) as :class:`Hull`) nearest to ``x`` (3,), into ``out`` (which may be ``x``): ``x``
    itself inside.

    Outside, the nearest point is on a face whose plane ``x`` is beyond (the vector from it to
    ``x`` lies in the normal cone there, spanned by the normals of the faces through it, and
    one of those must point toward ``x``), so only those faces are searched. Why nearest,
    not radial toward the centroid: the nearest-point map onto a convex set is
    non-expansive (it never moves faster than ``x``), where the radial one amplifies motion
    across a thin hull without bound."""
    x0, x1, x2 = x[0], x[1], x[2]
    b0, b1, b2 = x0, x1, x2
    best = np.inf
    for f in range(faces.shape[0]):
        e = equations[f]
        if e[0] * x0 + e[1] * x1 + e[2] * x2 + e[3] <= 0.0:
            continue
        n0, n1, n2 = _nearest_on_triangle(
            x, vertices[faces[f, 0]], vertices[faces[f, 1]], vertices[faces[f, 2]]
        )
        d = (n0 - x0) ** 2 + (n1 - x1) ** 2 + (n2 - x2) ** 2
        if d < best:
            best, b0, b1, b2 = d, n0, n1, n2
    out[0], out[1], out[2] = b0, b1, b2


@numba.njit(cache=True, nogil=True)
def _nearest_points(vertices, faces, equations, points, out):
    for i in range(points.shape[0]):
        nearest_on_hull(vertices, faces, equations, points[i], out[i])


def nearest_points(hull: Hull, points_m: np.ndarray) -> np.ndarray:
    """(N, 3) the points of ``hull`` nearest to (N, 3) ``points_m`` (:func:`nearest_on_hull`)."""
    pts = np.ascontiguousarray(np.atleast_2d(points_m), dtype=np.float64)
    out = np.empty_like(pts)
    faces = np.ascontiguousarray(hull.faces, dtype=np.int64)
    _nearest_points(hull.vertices_m, faces, hull.equations, pts, out)
    return out
