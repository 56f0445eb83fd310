"""`mapping.separation: kept`: eq. (23) for the midpoint of a pair's two master tips, the tips
placed about it at the master's own separation.

The expectations are computed here from the frames themselves (eqs. 22-23 written out with
T_SG T_MG^-1) and, for the mapping, from both hands' forward kinematics: the slave thumb-finger
distance against the master's, which the pair's scale b multiplies under the paper's rule."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HANDS

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.metrics import tip_distance_m
from hhm_cli.evaluation.motion import pinch_motion
from hhm_cli.mapping import pipeline
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.pair_file import load_pair

SEEDS = range(3000, 3006)  # generated pinches, never used to choose anything here


@pytest.fixture(scope="module")
def mappers(seed_build):
    spec = load_pair(HANDS / "paradigmatic_ubhand.yaml")

    def with_separation(mode: str) -> HybridMapper:
        mapping = dataclasses.replace(spec.mapping, separation=mode)
        return HybridMapper(seed_build.artifact, dataclasses.replace(spec, mapping=mapping))

    return with_separation("scaled"), with_separation("kept")


def _eq_22_23(p_m, t_mg, t_sg, b):
    """The paper's eqs. (22)-(23), written out here from the text: the master tip in {G_M}
    (T_MG^-1 p), placed in the slave hand by T_SG, scaled by b about the slave centroid g_S."""
    in_hand = t_sg @ np.linalg.solve(t_mg, np.append(p_m, 1.0))
    g_s = t_sg[:3, 3]
    return b * (in_hand[:3] - g_s) + g_s


def test_the_compiled_targets_are_eq_23_of_the_midpoint_plus_the_turned_offset(mappers, seed_build):
    """The mapping kernel's Cartesian target of each tip, for random master tips about each
    pair's centroid: with 'kept', eqs. (22)-(23) written out (T_SG T_MG^-1) for the midpoint
    of the pair's two tips plus the tip's offset from it turned by R_SG R_MG^T, not scaled;
    with 'scaled', eqs. (22)-(23) of the tip itself."""
    rng = np.random.default_rng(7)
    for mapper, kept in zip(mappers, (False, True)):
        ints, floats, _ = mapper._kernel_data(mapper._params_track)
        n_tips = floats[2].shape[0]
        out, mid = np.empty(3), np.empty(3)
        for index, pair in enumerate(seed_build.artifact.pairs):
            t_mg, t_sg = pair.master.transform_g_in_hand, pair.slave.transform_g_in_hand
            thumb, finger = int(ints[10][index]), int(ints[11][index])
            turn = t_sg[:3, :3] @ t_mg[:3, :3].T
            for _ in range(20):
                m_pos = pair.master.centroid_m + rng.normal(scale=0.02, size=(n_tips, 3))
                centre = 0.5 * (m_pos[thumb] + m_pos[finger])
                for tip in (thumb, finger):
                    pipeline._pair_target(ints, floats, index, m_pos, tip, out, mid)
                    if kept:
                        expected = _eq_22_23(centre, t_mg, t_sg, pair.b)
                        expected = expected + turn @ (m_pos[tip] - centre)
                    else:
                        expected = _eq_22_23(m_pos[tip], t_mg, t_sg, pair.b)
                    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-14)


def test_a_gap_inside_the_hull_is_the_masters_with_kept_and_b_times_it_with_scaled(mappers):
    """Frames of generated pinches where the pinching pair's k = 1 and the master's gap is
    2-20 mm: with 'kept' the slave gap (its FK) is the master's (median within 0.05 mm); with
    'scaled' (eq. 23) it is b times the master's (the seed pair's b: 0.96 to 1.28); the two
    rules' gaps differ on these frames by at least four times the bound (checked too; about
    six times measured: 0.3 mm)."""
    scaled, kept = mappers
    off_kept, off_scaled, apart = [], [], []
    for seed in SEEDS:
        motion = pinch_motion(scaled.master, np.random.default_rng(seed))
        finger = motion.fingers_at(0)[0]
        pair = scaled.pair_fingers.index(finger)
        d_master = tip_distance_m(scaled.master, motion.q, finger)
        b = scaled.artifact.pairs[pair].b
        for mapper, offs, factor in ((kept, off_kept, 1.0), (scaled, off_scaled, b)):
            result = mapper.map_batch(motion.q)
            rows = (result.k[:, pair] == 1.0) & (d_master > 0.002) & (d_master < 0.02)
            assert rows.sum() > 10, (seed, finger)
            d_slave = tip_distance_m(mapper.slave, result.q_slave[rows], finger)
            offs.extend(np.abs(d_slave - factor * d_master[rows]))
            if mapper is kept:
                apart.extend(abs(b - 1.0) * d_master[rows])
    assert np.median(off_kept) < 5e-5
    assert np.median(off_scaled) < 5e-5
    assert np.median(apart) > 4 * 5e-5  # the rules differ by 4x the bound at least (0.3 mm)


def test_kept_output_stays_within_the_slave_limits_and_stream_equals_batch(mappers):
    _, kept = mappers
    motion = pinch_motion(kept.master, np.random.default_rng(SEEDS[0]))
    batch = kept.map_batch(motion.q)
    kept.reset()
    stream = np.array([kept.map(q).q_slave for q in motion.q])
    kept.reset()
    np.testing.assert_allclose(stream, batch.q_slave, rtol=0, atol=1e-9)
    assert (batch.q_slave >= kept.slave.lower_rad).all()
    assert (batch.q_slave <= kept.slave.upper_rad).all()


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("separation: wide", r"mapping\.separation.*wide.*scaled, kept"),
        ("pinch_closure: glue", r"mapping\.pinch_closure.*glue.*rounds, joint"),
    ],
)
def test_an_unknown_mapping_choice_is_refused_with_the_choices(tmp_path, line, match):
    text = (HANDS / "paradigmatic_ubhand.yaml").read_text()
    text = text.replace("master: paradigmatic.yaml", f"master: {HANDS / 'paradigmatic.yaml'}")
    text = text.replace("slave: ubhand.yaml", f"slave: {HANDS / 'ubhand.yaml'}")
    text = text.replace("mapping:\n", f"mapping:\n  {line}\n")
    path = tmp_path / "pair.yaml"
    path.write_text(text)
    with pytest.raises(HhmError, match=match):
        load_pair(path)


def test_the_thumb_band_fit_aims_where_kept_takes_the_thumb(mappers, seed_build):
    """The band fit of ``hhm pair init`` (hhm_cli/mapping/thumb_fit.py) under 'kept': its
    thumb target for a master thumb and finger tip is the compiled kernel's (a separate,
    compiled implementation of the same rule), and the fit problem's targets are not eq. (23)
    of the thumb tip alone, which they were before."""
    from hhm_cli.mapping.thumb_fit import band_problem, kept_thumb_targets

    scaled, kept = mappers
    ints, floats, _ = kept._kernel_data(kept._params_track)
    n_tips = floats[2].shape[0]
    out, mid = np.empty(3), np.empty(3)
    rng = np.random.default_rng(11)
    for index, pair in enumerate(kept.pair_runtimes):
        thumb, finger = int(ints[10][index]), int(ints[11][index])
        centroid = seed_build.artifact.pairs[index].master.centroid_m
        for _ in range(20):
            m_pos = centroid + rng.normal(scale=0.02, size=(n_tips, 3))
            pipeline._pair_target(ints, floats, index, m_pos, thumb, out, mid)
            ours = kept_thumb_targets(pair.cartesian, m_pos[[thumb]], m_pos[[finger]])[0]
            np.testing.assert_allclose(ours, out, rtol=0, atol=1e-14)

    problem_kept, problem_scaled = band_problem(kept), band_problem(scaled)
    thumb = kept.master.finger("thumb")
    tips = thumb.tip_positions(problem_kept.q_m)
    f = np.column_stack([p.transition.value(tips) for p in kept.pair_runtimes])
    alone = np.empty_like(tips)
    for j, p in enumerate(kept.pair_runtimes):
        sel = np.argmax(f, axis=1) == j
        alone[sel] = p.cartesian.apply(tips[sel])
    moved = np.linalg.norm(problem_kept.target - alone, axis=1)
    assert np.median(moved) > 1e-3  # kept targets are not the thumb's eq. (23) ...
    assert len(problem_kept.q_m) <= len(problem_scaled.q_m)  # ... and need a finger in H_s too
