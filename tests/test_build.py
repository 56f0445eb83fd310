"""The offline build (eqs. 1-10, 18-23): hull properties, transition, frames, artifact I/O."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
import yaml
from conftest import HANDS
from scipy.interpolate import RBFInterpolator
from scipy.spatial import ConvexHull, cKDTree
from typer.testing import CliRunner

from hhm_cli.build.artifact import read_artifact, write_artifact
from hhm_cli.build.frames import (
    CartesianMap,
    cartesian_targets,
    tip_rotation_in_base,
)
from hhm_cli.build.hull import RadialTransition, RbfTransition, grid_interior
from hhm_cli.cli import app
from hhm_cli.errors import ArtifactError, StaleArtifactError
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import build_hand
from hhm_cli.model.pair_file import BuildParams, load_pair

runner = CliRunner()


def _sides(artifact):
    for pair in artifact.pairs:
        yield pair, "master", pair.master
        yield pair, "slave", pair.slave


def test_seed_pair_builds_all_four_pairs(seed_build):
    assert seed_build.artifact.pair_fingers == ("index", "middle", "ring", "little")
    assert dict(seed_build.artifact.excluded) == {}


def test_every_point_of_p_is_inside_or_on_h(seed_build):
    """Eq. (7): H is the convex hull of P."""
    for pair, side_name, side in _sides(seed_build.artifact):
        dist = side.hull.signed_distance(side.points_m)
        assert dist.max() <= 1e-12, (pair.finger, side_name, dist.max())
        # and the hull's vertices are points of P (each one exactly, by nearest neighbour)
        nearest, _ = cKDTree(side.points_m).query(side.hull.vertices_m)
        assert nearest.max() <= 1e-12, (pair.finger, side_name, nearest.max())
        # and it is P's hull, not a smaller one: the same volume as Qhull's of P
        assert side.hull.volume_m3 == pytest.approx(ConvexHull(side.points_m).volume, rel=1e-9)


def test_centroid_is_inside_h_and_is_the_grid_mean(seed_build):
    """Eq. (8): g = mean of the grid points inside H, and g lies inside H."""
    for pair, side_name, side in _sides(seed_build.artifact):
        assert side.hull.signed_distance(side.centroid_m[None])[0] < -1e-4, (pair.finger, side_name)
        again = grid_interior(side.hull, side.grid_origin_m, side.granularity_m)
        assert again.count == side.interior_count
        np.testing.assert_allclose(again.centroid_m, side.centroid_m, atol=1e-15)


def test_grid_interior_matches_brute_force():
    """The closed-form line-interval count of eq. (8) equals testing every grid point."""
    rng = np.random.default_rng(5)
    from hhm_cli.build.hull import convex_hull

    hull = convex_hull(rng.normal(size=(200, 3)) * 0.01)
    origin = np.array([-0.0503, -0.0507, -0.05002])
    d = 0.001
    axes = [origin[i] + d * np.arange(110) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    inside = grid[hull.contains(grid, tol=1e-12)]
    fast = grid_interior(hull, origin, d)
    assert fast.count == len(inside)
    np.testing.assert_allclose(fast.centroid_m, inside.mean(axis=0), atol=1e-15)


def test_grid_interior_of_a_large_hull_is_counted_in_bounded_memory(monkeypatch):
    """A large hand's hull (a LEAP hand's: 190 x 150 grid lines, thousands of facets) took
    gigabytes when every line met every facet at once. Counted a chunk of lines at a time
    the peak is a fraction of that (numpy's allocations are traced), and a tiny chunk
    counts what the brute force does."""
    import tracemalloc

    from hhm_cli.build import hull as hull_mod
    from hhm_cli.build.hull import convex_hull

    rng = np.random.default_rng(7)
    big = rng.normal(size=(1500, 3))
    big = convex_hull(0.06 * big / np.linalg.norm(big, axis=1, keepdims=True))  # a sphere
    lines_times_facets = 61 * 61 * len(big.equations)  # d = 2 mm
    monkeypatch.setattr(hull_mod, "INTERIOR_CHUNK", lines_times_facets // 50)
    tracemalloc.start()
    grid_interior(big, np.full(3, -0.0605), 0.002)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 0.25 * 8 * lines_times_facets  # all at once: 3x one float per pair

    small = convex_hull(rng.normal(size=(60, 3)) * 0.01)
    origin, d = np.array([-0.0503, -0.0507, -0.05002]), 0.001
    axes = [origin[i] + d * np.arange(110) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    inside = grid[small.contains(grid, tol=1e-12)]
    monkeypatch.setattr(hull_mod, "INTERIOR_CHUNK", 7 * len(small.equations))
    chunked = grid_interior(small, origin, d)
    assert chunked.count == len(inside)
    np.testing.assert_allclose(chunked.centroid_m, inside.mean(axis=0), atol=1e-15)


def test_contact_refinement_lists_neighbours_in_bounded_memory(monkeypatch):
    """The refinement's first frontier is the whole sampled contact set (a million voxels on
    a LEAP-sized hand), whose 26 neighbours each were one array of gigabytes. Listed a chunk
    at a time: the set a brute force over the grid gives, in a small fraction of that."""
    import tracemalloc

    from hhm_cli.build import workspace as ws
    from hhm_cli.build.workspace import VoxelGrid

    grid = VoxelGrid(np.zeros(3), 0.001, (40, 50, 60))
    rng = np.random.default_rng(3)
    contact = rng.random(grid.size) < 0.02
    tested = rng.random(grid.size) < 0.3
    frontier = np.flatnonzero(contact)
    shape = np.array(grid.shape)
    near = np.zeros(grid.shape, dtype=bool)  # brute force: dilate by one voxel, every way
    c3 = contact.reshape(grid.shape)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for dk in (-1, 0, 1):
                src = c3[
                    max(0, -di) : grid.shape[0] - max(0, di),
                    max(0, -dj) : grid.shape[1] - max(0, dj),
                    max(0, -dk) : grid.shape[2] - max(0, dk),
                ]
                near[
                    max(0, di) : grid.shape[0] - max(0, -di) or None,
                    max(0, dj) : grid.shape[1] - max(0, -dj) or None,
                    max(0, dk) : grid.shape[2] - max(0, -dk) or None,
                ] |= src
    expected = np.flatnonzero(near.ravel() & ~contact & ~tested)
    monkeypatch.setattr(ws, "NEIGHBOUR_CHUNK", 97)
    got = ws._untested_neighbours(grid, frontier, shape, contact, tested)
    np.testing.assert_array_equal(got, expected)

    monkeypatch.setattr(ws, "NEIGHBOUR_CHUNK", 10_000)
    big = VoxelGrid(np.zeros(3), 0.001, (100, 100, 100))
    frontier = np.arange(100_000, 300_000) * 3
    none = np.zeros(big.size, dtype=bool)
    tracemalloc.start()
    ws._untested_neighbours(big, frontier, np.array(big.shape), none, none)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    all_at_once = frontier.size * 26 * 3 * 8  # the (N, 26, 3) int64 candidates alone
    assert peak < 0.5 * all_at_once  # all at once: 2.4x this


def test_scaled_hull_vertices_are_exactly_scaled(seed_build):
    """Eq. (9): h_s = s (h - g) + g, and the scaled facet equations hold for them; s is the
    pair's own where the pair file gives one (the seed pair's little: 2.6, the rest 2.2)."""
    scales = {"index": 2.2, "middle": 2.2, "ring": 2.2, "little": 2.6}
    for pair, _, side in _sides(seed_build.artifact):
        s = scales[pair.finger]
        expected = s * (side.hull.vertices_m - side.centroid_m) + side.centroid_m
        np.testing.assert_allclose(side.scaled.vertices_m, expected, atol=1e-15)
        assert np.abs(side.scaled.signed_distance(side.scaled.vertices_m)).max() < 1e-12


def test_rbf_is_one_on_h_vertices_and_zero_on_hs_vertices(seed_build):
    """Eq. (10): the linear RBF interpolates (h_i, 1) and (h_s,i, 0) to 1e-9."""
    for pair in seed_build.artifact.pairs:
        rbf = pair.rbf
        np.testing.assert_allclose(rbf.rbf(pair.master.hull.vertices_m), 1.0, atol=1e-9)
        np.testing.assert_allclose(rbf.rbf(pair.master.scaled.vertices_m), 0.0, atol=1e-9)


def test_rbf_weights_match_scipy(seed_build):
    """The stored weights are the linear-kernel RBF with a degree-1 tail: same values as
    scipy's RBFInterpolator (independent solver) at random points."""
    pair = seed_build.artifact.pair("index")
    rbf = pair.rbf
    ref = RBFInterpolator(rbf.nodes_m, rbf.node_values, kernel="linear", degree=1)
    rng = np.random.default_rng(1)
    pts = pair.master.centroid_m + rng.normal(scale=0.01, size=(500, 3))
    np.testing.assert_allclose(rbf.rbf(pts), ref(pts), atol=1e-7)


def _points_in_band(side, scale, n, rng):
    """Random points of B_H = B_Hs minus B_H, by sampling rays from g. Where a ray leaves H
    is found from H's facet planes directly (the nearest plane the ray crosses), not from the
    transition's gauge the tests then check."""
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    normals, offsets = side.hull.equations[:, :3], side.hull.equations[:, 3]
    g = side.centroid_m
    along = dirs @ normals.T  # (n, F): how fast the ray nears each plane
    room = -(normals @ g + offsets)  # (F,) > 0: g is inside every plane
    with np.errstate(divide="ignore"):
        hits = np.where(along > 0, room / along, np.inf)
    radius = hits.min(axis=1)
    t = rng.uniform(1.0, scale, n)
    return g + dirs * (radius * t)[:, None], t


def test_transitions_stay_in_unit_interval_on_the_band(seed_build):
    """f within [0, 1] on random points of B_H (after clipping), for both transitions."""
    rng = np.random.default_rng(2)
    for pair in seed_build.artifact.pairs:
        s = seed_build.artifact.params.scale_of(pair.finger)
        pts, _ = _points_in_band(pair.master, s, 2000, rng)
        for trans in (pair.rbf, RadialTransition.fit(pair.master.hull, pair.master.centroid_m, s)):
            f = trans.value(pts)
            assert np.isfinite(f).all() and f.min() >= 0.0 and f.max() <= 1.0


def test_radial_transition_is_linear_along_rays_and_continuous(seed_build):
    """The default transition: 1 on H, 0 on H_s, linear in between along each ray from g
    (eq. 10's "linear interpolation" of h_i and h_s,i), hence continuous."""
    rng = np.random.default_rng(3)
    for pair in seed_build.artifact.pairs:
        s = seed_build.artifact.params.scale_of(pair.finger)
        side = pair.master
        trans = RadialTransition.fit(side.hull, side.centroid_m, s)
        np.testing.assert_allclose(trans.value(side.hull.vertices_m), 1.0, atol=1e-9)
        np.testing.assert_allclose(trans.value(side.scaled.vertices_m), 0.0, atol=1e-9)
        pts, t = _points_in_band(side, s, 2000, rng)
        np.testing.assert_allclose(trans.value(pts), (s - t) / (s - 1.0), atol=1e-9)
        # Lipschitz: a 10 um step changes f by at most 10 um * max |gauge normal| / (s - 1)
        step = rng.normal(size=pts.shape)
        step *= 1e-5 / np.linalg.norm(step, axis=1, keepdims=True)
        bound = 1e-5 * np.linalg.norm(trans.gauge_normals, axis=1).max() / (s - 1.0)
        assert np.abs(trans.value(pts + step) - trans.value(pts)).max() <= bound * (1 + 1e-9)


def _extent_along(equations: np.ndarray, direction: np.ndarray, origin: np.ndarray) -> float:
    """max |direction . (p - origin)| over the hull {p : A p + c <= 0}, by linear programming
    on its faces: another algorithm than the implementation's walk over the vertices."""
    from scipy.optimize import linprog

    a, c = equations[:, :3], -equations[:, 3]
    best = 0.0
    for sign in (1.0, -1.0):
        res = linprog(-sign * direction, A_ub=a, b_ub=c, bounds=[(None, None)] * 3)
        assert res.status == 0
        best = max(best, abs(direction @ (res.x - origin)))
    return best


def test_scale_b_satisfies_eq_21(seed_build):
    """Eq. (21): max |x| over b * MH* (in {G}) equals max |x| over SH*, with each extent found
    by a linear program over the hull's faces (not its vertices)."""
    for pair in seed_build.artifact.pairs:
        m, s = pair.master, pair.slave
        m_x = _extent_along(m.hull.equations, m.transform_g_in_hand[:3, 0], m.centroid_m)
        s_x = _extent_along(s.hull.equations, s.transform_g_in_hand[:3, 0], s.centroid_m)
        assert pair.b * m_x == pytest.approx(s_x, rel=1e-7)


def test_g_frames_are_rigid_and_at_the_centroids(seed_build):
    for _, _, side in _sides(seed_build.artifact):
        rot = side.transform_g_in_hand[:3, :3]
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        np.testing.assert_allclose(side.transform_g_in_hand[:3, 3], side.centroid_m)


def test_cartesian_map_equals_eqs_22_23(seed_build):
    """The affine form used online equals eqs. (22)-(23) written out with T_SG T_MG^-1; the
    master centroid maps to the slave centroid."""
    rng = np.random.default_rng(4)
    for pair in seed_build.artifact.pairs:
        t_mg = pair.master.transform_g_in_hand
        t_sg = pair.slave.transform_g_in_hand
        pts = pair.master.centroid_m + rng.normal(scale=0.02, size=(100, 3))
        fast = CartesianMap.from_frames(t_mg, t_sg, pair.b).apply(pts)
        np.testing.assert_allclose(fast, cartesian_targets(pts, t_mg, t_sg, pair.b), atol=1e-15)
        centre = CartesianMap.from_frames(t_mg, t_sg, pair.b).apply(pair.master.centroid_m[None])
        np.testing.assert_allclose(centre[0], pair.slave.centroid_m, atol=1e-15)


def test_cartesian_map_pulls_outside_targets_onto_the_slave_hull(seed_build):
    """mapping.pull_into_slave_hull: a target outside S_H goes to the hull's nearest point
    (trimesh's closest point of each face, the least over the faces: a different
    algorithm); a target inside stays where eqs. (22)-(23) put it; and the pull never moves
    a target further than the unpulled one moved (nearest-point maps onto convex sets are
    non-expansive), which the radial pull of before broke on thin hulls."""
    import trimesh

    rng = np.random.default_rng(5)
    for pair in seed_build.artifact.pairs:
        t_mg, t_sg = pair.master.transform_g_in_hand, pair.slave.transform_g_in_hand
        hull = pair.slave.hull
        plain = CartesianMap.from_frames(t_mg, t_sg, pair.b)
        pulled = CartesianMap.from_frames(t_mg, t_sg, pair.b, hull)
        pts = pair.master.centroid_m + rng.normal(scale=0.04, size=(400, 3))
        free, moved = plain.apply(pts), pulled.apply(pts)
        outside = hull.signed_distance(free) > 0.0
        assert 20 < outside.sum() < 380
        np.testing.assert_allclose(moved[~outside], free[~outside], rtol=0, atol=1e-15)
        tri = hull.vertices_m[hull.faces]
        out_pts = free[outside]
        each = trimesh.triangles.closest_point(
            np.tile(tri, (len(out_pts), 1, 1)), np.repeat(out_pts, len(tri), axis=0)
        ).reshape(len(out_pts), len(tri), 3)
        nearest = each[
            np.arange(len(out_pts)), np.linalg.norm(each - out_pts[:, None], axis=2).argmin(1)
        ]
        np.testing.assert_allclose(moved[outside], nearest, rtol=0, atol=1e-12)
        near = pts + rng.normal(scale=1e-3, size=pts.shape)
        step_pulled = np.linalg.norm(pulled.apply(near) - moved, axis=1)
        step_free = np.linalg.norm(plain.apply(near) - free, axis=1)
        assert (step_pulled <= step_free + 1e-12).all()


def test_orientation_compensation_maps_home_to_home(seed_build, seed_pair):
    """Eqs. (18)-(19): R_SM M_R_o(home) = S_R_o(home), with home = q_M = 0 and its joint map."""
    master, slave = build_hand(seed_pair.master), build_hand(seed_pair.slave)
    jm = JointMap.from_pair(seed_pair, master, slave)
    q_m = np.clip(np.zeros(20), master.lower_rad, master.upper_rad)
    q_s = jm.apply_clamped(q_m[None])[0]
    for role, r_sm in seed_build.artifact.orientation_compensation.items():
        np.testing.assert_allclose(r_sm.T @ r_sm, np.eye(3), atol=1e-12)
        r_m = tip_rotation_in_base(master.finger(role), q_m[master.slices[role]])
        r_s = tip_rotation_in_base(slave.finger(role), q_s[slave.slices[role]])
        np.testing.assert_allclose(r_sm @ r_m, r_s, atol=1e-12)


def test_artifact_round_trip(seed_build, tmp_path):
    """Write, load: every array and scalar is equal."""
    a = seed_build.artifact
    path = write_artifact(a, tmp_path / "copy.h5")
    b = read_artifact(path)
    assert (b.pair_name, b.input_sha256, b.params, b.excluded) == (
        a.pair_name,
        a.input_sha256,
        a.params,
        dict(a.excluded),
    )
    assert b.inputs == a.inputs
    for pa, pb in zip(a.pairs, b.pairs, strict=True):
        assert (pa.finger, pa.master_finger, pa.b) == (pb.finger, pb.master_finger, pb.b)
        for sa, sb in ((pa.master, pb.master), (pa.slave, pb.slave)):
            for field in ("vertices_m", "faces", "equations"):
                np.testing.assert_array_equal(getattr(sa.hull, field), getattr(sb.hull, field))
                np.testing.assert_array_equal(getattr(sa.scaled, field), getattr(sb.scaled, field))
            for field in ("centroid_m", "transform_g_in_hand", "points_index", "grid_origin_m"):
                np.testing.assert_array_equal(getattr(sa, field), getattr(sb, field))
            assert (sa.point_count, sa.interior_count) == (sb.point_count, sb.interior_count)
        for field in ("nodes_m", "node_values", "weights", "poly"):
            np.testing.assert_array_equal(getattr(pa.rbf, field), getattr(pb.rbf, field))
    for role, rot in a.orientation_compensation.items():
        np.testing.assert_array_equal(rot, b.orientation_compensation[role])
    with h5py.File(path) as f:  # units are recorded on every dataset
        assert f["pairs/index/master/hull_vertices_m"].attrs["unit"] == "m"


def test_stale_artifact_is_refused(seed_build, tmp_path):
    """An artifact built from other hand-file contents than the given ones is refused with a
    message naming the changed file and saying to rebuild; a copied checkout is still fresh."""
    for name in ("paradigmatic.yaml", "ubhand.yaml", "paradigmatic_ubhand.yaml"):
        shutil.copy(HANDS / name, tmp_path / name)
    read_artifact(seed_build.path, load_pair(tmp_path / "paradigmatic_ubhand.yaml"))  # same bytes
    text = (tmp_path / "ubhand.yaml").read_text()
    (tmp_path / "ubhand.yaml").write_text(text.replace("[43, 5.9, 134.48]", "[43, 5.9, 135.0]"))
    with pytest.raises(
        StaleArtifactError, match=r"ubhand.yaml changed since it was built.*rebuild"
    ):
        read_artifact(seed_build.path, load_pair(tmp_path / "paradigmatic_ubhand.yaml"))
    allegro = load_pair(HANDS / "paradigmatic_allegro.yaml")
    with pytest.raises(StaleArtifactError, match="other input files"):
        read_artifact(seed_build.path, allegro)


def test_truncated_foreign_and_missing_files_are_refused(seed_build, tmp_path):
    data = seed_build.path.read_bytes()
    (tmp_path / "cut.h5").write_bytes(data[: len(data) // 2])
    with pytest.raises(ArtifactError, match=r"cut\.h5"):
        read_artifact(tmp_path / "cut.h5")
    with h5py.File(tmp_path / "foreign.h5", "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(ArtifactError, match="not an hhm artifact"):
        read_artifact(tmp_path / "foreign.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(ArtifactError, match="not a readable HDF5"):
        read_artifact(tmp_path / "text.h5")
    with pytest.raises(ArtifactError, match="not found"):
        read_artifact(tmp_path / "absent.h5")
    shutil.copy(seed_build.path, tmp_path / "v9.h5")
    with h5py.File(tmp_path / "v9.h5", "a") as f:
        f.attrs["format_version"] = 9
    with pytest.raises(ArtifactError, match="format version 9"):
        read_artifact(tmp_path / "v9.h5")
    shutil.copy(seed_build.path, tmp_path / "partial.h5")
    with h5py.File(tmp_path / "partial.h5", "a") as f:
        del f["pairs/ring/slave/centroid_m"]
    with pytest.raises(ArtifactError, match="incomplete or damaged"):
        read_artifact(tmp_path / "partial.h5")
    for n, text in enumerate(("{little", '{"little": "wide"}', "[2.6]")):
        shutil.copy(seed_build.path, tmp_path / f"scales{n}.h5")
        with h5py.File(tmp_path / f"scales{n}.h5", "a") as f:
            f["params"].attrs["finger_scales"] = text
        with pytest.raises(ArtifactError, match=rf"scales{n}\.h5.*damaged"):
            read_artifact(tmp_path / f"scales{n}.h5")


def test_failed_write_leaves_no_file(seed_build, tmp_path, monkeypatch):
    """Written to a temporary file and renamed: a failure mid-write leaves nothing behind,
    and is one OutputError line naming the file."""
    import hhm_cli.build.artifact as artifact_mod
    from hhm_cli.errors import OutputError

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(artifact_mod, "_write_hull", boom)
    with pytest.raises(OutputError, match=r"out\.h5: cannot write: disk full"):
        write_artifact(seed_build.artifact, tmp_path / "out.h5")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_pair_whose_tips_cannot_meet_is_left_out(tmp_path):
    """A little finger moved 0.5 m away cannot touch the thumb: reported and left out."""
    from conftest import kept_dir

    from hhm_cli.build.builder import ensure_artifact

    here = kept_dir("far-little")  # kept between runs: the same files reuse the build
    doc = yaml.safe_load((HANDS / "paradigmatic.yaml").read_text())
    doc["fingers"][4]["dh"]["base"]["translation"] = [0, -24, 573]
    (here / "far.yaml").write_text(yaml.safe_dump(doc))
    pair_doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    pair_doc.update(master="far.yaml", slave="ubhand")
    pair_doc.setdefault("build", {}).update(granularity_mm=4.0, scale=1.2, tip_step_mm=8.0)
    (here / "pair.yaml").write_text(yaml.safe_dump(pair_doc))
    artifact = ensure_artifact(here / "pair.yaml", here / "far.h5").artifact
    assert "little" not in artifact.pair_fingers
    # the exact test's minimum, at least the bases' distance (551 mm) less both fingers'
    # link lengths from the hand file (thumb 85 mm, little under 100 mm)
    why = artifact.excluded["little"]
    assert why.startswith("master: the tips come no closer than "), why
    distance_mm = float(why.split("no closer than ")[1].split(" mm")[0])
    assert distance_mm >= 551 - 85 - 100, why
    assert artifact.pair_fingers == ("index", "middle", "ring")


def test_allegro_builds_the_pairs_it_has(shared_build):
    """The 4-finger Allegro (URDF from example-robot-data) builds thumb-index/middle/ring, at
    its shipped settings (the artifact the shipped-slave tests map with, built once)."""
    artifact = shared_build(HANDS / "paradigmatic_allegro.yaml").artifact
    assert artifact.pair_fingers == ("index", "middle", "ring")
    for pair in artifact.pairs:
        assert pair.slave.hull.volume_m3 > 1e-6 and pair.b > 0


def test_cli_build_reuses_and_force_rebuilds(seed_build, tmp_path):
    out = tmp_path / "cli.h5"
    shutil.copy(seed_build.path, out)
    result = runner.invoke(app, ["build", str(HANDS / "paradigmatic_ubhand.yaml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "up to date, reused" in result.stdout
    assert "index    master" in result.stdout
    # a different scale is a different artifact: the existing file is not reused
    result = runner.invoke(
        app,
        ["build", str(HANDS / "paradigmatic_ubhand.yaml"), "-o", str(out), "--scale", "0.9"],
    )
    assert result.exit_code == 2 and "must be within (1, 10]" in result.stderr


def test_cli_inspect_export_plot(seed_build, tmp_path):
    import json

    import trimesh

    result = runner.invoke(app, ["inspect", str(seed_build.path), "--json"])
    assert result.exit_code == 0
    doc = json.loads(result.stdout)
    assert [p["finger"] for p in doc["pairs"]][::2] == ["index", "middle", "ring", "little"]
    assert doc["params"]["scale"] == 2.2  # the seed pair file's s (docs/mapping.md)
    assert doc["params"]["finger_scales"] == {"little": 2.6}  # and the little pair's own
    assert [p["s"] for p in doc["pairs"]] == [2.2] * 6 + [2.6] * 2
    glb = tmp_path / "h.glb"
    assert runner.invoke(app, ["export", str(seed_build.path), "-o", str(glb)]).exit_code == 0
    scene = trimesh.load(glb)
    assert "master_index" in scene.geometry and len(scene.geometry) == 16
    mesh = scene.geometry["master_index"]
    assert mesh.volume == pytest.approx(seed_build.artifact.pair("index").master.hull.volume_m3)
    stl = tmp_path / "stl"
    result = runner.invoke(app, ["export", str(seed_build.path), "--format", "stl", "-o", str(stl)])
    assert result.exit_code == 0 and len(list(stl.glob("*.stl"))) == 16
    bad = runner.invoke(app, ["export", str(seed_build.path), "--format", "obj"])
    assert bad.exit_code == 2 and "glb, stl, ply" in bad.stderr
    png = tmp_path / "hulls.png"
    assert runner.invoke(app, ["plot", str(seed_build.path), "-o", str(png)]).exit_code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ensure_artifact_default_path_is_named_from_pair_and_hash(seed_pair):
    from hhm_cli.build.builder import default_artifact_path

    path = default_artifact_path(seed_pair)
    assert path.name.startswith("paradigmatic_ubhand-") and path.suffix == ".h5"
    other = default_artifact_path(seed_pair, BuildParams(0.001, 1.3, 0.003))
    assert other != path


def test_rbf_meets_its_conditions_on_the_whole_surfaces(seed_build):
    """Conditions (i)-(ii) after eq. (10): f = 1 on all of dH and 0 on all of dH_s, within
    0.02 (issue 12), checked at fresh area-uniform surface points (another seed than the
    nodes' and the refinement's candidates'); with the vertices alone as nodes it is far off
    (what the surface nodes are for), and with the uniform surface nodes alone, unrefined,
    above 0.02 somewhere (what the refinement is for). The refinement's constants were chosen
    on this pair (docs/build.md gives what they do for the others)."""
    from hhm_cli.build.hull import surface_points

    unrefined_worst = 0.0
    for pair in seed_build.artifact.pairs:
        rng = np.random.default_rng(99)
        inner = surface_points(pair.rbf.inner, 20000, rng)
        outer = surface_points(pair.rbf.outer, 20000, rng)
        np.testing.assert_allclose(pair.rbf.rbf(inner), 1.0, atol=0.02)
        np.testing.assert_allclose(pair.rbf.rbf(outer), 0.0, atol=0.02)
        uniform = RbfTransition.fit(pair.master.hull, pair.master.scaled, refine_rounds=0)
        unrefined_worst = max(unrefined_worst, np.abs(uniform.rbf(outer)).max())
        # points really on the surfaces: on a facet plane, inside every other
        assert (
            np.abs(pair.rbf.inner.equations[:, :3] @ inner.T + pair.rbf.inner.equations[:, 3:])
            .min(axis=0)
            .max()
            < 1e-12
        )
        vertices_only = RbfTransition.fit(pair.master.hull, pair.master.scaled, 0, 0)
        assert np.abs(vertices_only.rbf(outer)).max() > 0.2
    assert unrefined_worst > 0.02


@pytest.mark.slow
def test_an_artifact_whose_checkout_is_gone_maps_with_the_shipped_files(tmp_path):
    """An artifact is keyed on its inputs' content, not their paths (a copied checkout, a
    cache shared between clones): built from a copy of hands/ that is then removed, it loads
    with the shipped pair and master of the same content; were the content other, it would
    be refused as stale."""
    import shutil

    from conftest import kept_dir

    from hhm_cli.build.builder import ensure_artifact
    from hhm_cli.mapping.mapper import HybridMapper

    copy = tmp_path / "hands"
    shutil.copytree(HANDS, copy, ignore=shutil.ignore_patterns("models"))
    # kept between runs: a later run's copy has the same content, so the artifact built from
    # the first run's copy (removed with it) is reused, and still names that gone copy
    out = kept_dir("checkout-gone") / "seed.h5"
    ensure_artifact(copy / "paradigmatic_ubhand.yaml", out, granularity_m=3e-3)
    shutil.rmtree(copy)
    mapper = HybridMapper.from_files(out)
    assert mapper.pair.path == (HANDS / "paradigmatic_ubhand.yaml").resolve()
    assert mapper.pair.master.path == (HANDS / "paradigmatic.yaml").resolve()
