"""Pinch rounds (``mapping.pinch_rounds``) and the batch path's chunks that begin outside
every band.

Which inputs chose what: the mechanism was built on generated pinches with seeds 800-809
(seed pair); the round count (1) on seeds 900-919 (seed pair) and 1100-1109 (the other
shipped slaves) together with ``benchmarks/bench_map.py``'s speed, and the seed pair's 2
(with its fingers' orientation weight) on seeds 800-819 and the authors' motion;
``PINCH_FROM`` (0.5, the
first value tried) on the authors' motion, where the tracked, fresh-start and interrupted
paths had to agree. The seeds below (3000-3024) chose nothing.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import cached_pinches

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.motion import pinch_motion
from hhm_cli.evaluation.pinches import evaluate_pinches
from hhm_cli.mapping import pipeline
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model import threads
from hhm_cli.model.pair_file import load_pair

JUDGED = list(range(3000, 3020))
FIFTY = list(range(3000, 3050))


def _variant(seed_build, seed_pair, **mapping) -> HybridMapper:
    pair = dataclasses.replace(seed_pair, mapping=dataclasses.replace(seed_pair.mapping, **mapping))
    return HybridMapper(seed_build.artifact, pair)


@pytest.fixture(scope="module")
def judged_motions(seed_mapper):
    """The pinches of seeds 3000-3049, drawn once for every mapping of the seed pair below
    (the tests that share them run on one worker: their ``xdist_group``)."""
    return cached_pinches(seed_mapper, FIFTY)


@pytest.fixture(scope="module")
def one_pass(seed_build, seed_pair):
    """The seed pair without pinch rounds (the thumb's miss moves the finger, once)."""
    return _variant(seed_build, seed_pair, pinch_rounds=0)


@pytest.mark.xdist_group("seed_pinches")
def test_generated_pinches_close_to_half_a_millimetre(seed_mapper, one_pass, judged_motions):
    """Twenty generated pinches (rest -> a random reachable master pinch -> rest): the slave
    thumb-finger gap at contact, by Pinocchio FK of the output, is at most 0.5 mm with the
    shipped pair; in one pass the same pinches stay open by more than 1 mm somewhere, so the
    bound is what the rounds do. Smoothness is not paid for it: the worst slave step over the
    master step is within 10 % of the one-pass mapping's."""
    assert seed_mapper.pair.mapping.pinch_rounds == 2
    motions = judged_motions[: len(JUDGED)]
    rounds = evaluate_pinches(seed_mapper, JUDGED, motions=motions)
    once = evaluate_pinches(one_pass, JUDGED, motions=motions)
    assert max(o.gap_mm for o in rounds) <= 0.5
    assert max(o.gap_mm for o in once) > 1.0
    worst = max(o.worst_step_ratio for o in rounds)
    assert worst <= 1.1 * max(o.worst_step_ratio for o in once)


def test_rounds_do_not_make_the_answer_depend_on_the_path(seed_mapper):
    """Generated pinches mapped as a motion (tracking) and row by row from fresh starts (the
    multi-start) give the same slave joints, and a stream that misses frames maps every other
    frame as the uninterrupted one does."""
    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    for seed in range(3020, 3025):
        q = pinch_motion(seed_mapper.master, np.random.default_rng(seed), fingers=paired).q
        tracked = seed_mapper.map_batch(q).q_slave
        fresh = seed_mapper.map_batch(q, independent=True).q_slave
        assert np.abs(tracked - fresh).max() < 1e-6, seed
        kept = np.ones(len(q), dtype=bool)
        kept[np.random.default_rng(seed).random(len(q)) < 0.05] = False
        kept[0] = True
        assert np.abs(seed_mapper.map_batch(q[kept]).q_slave - tracked[kept]).max() < 1e-6


def test_batch_equals_the_stream_bit_for_bit(seed_mapper, reference_motion, monkeypatch):
    """With chunks of 37 rows many nominal chunk starts fall inside a band; each is moved to
    the first row outside every band, so ``map_batch`` equals ``map`` frame by frame exactly,
    on one worker or two."""
    monkeypatch.setattr(pipeline, "TRACK_CHUNK", 37)
    starts = pipeline.chunk_starts(seed_mapper._packed, seed_mapper._params_track, reference_motion)
    assert any(s % 37 for s in starts)  # some start was moved out of a band
    seed_mapper.reset()
    stream = np.array([seed_mapper.map(q).q_slave for q in reference_motion])
    seed_mapper.reset()
    for count in (1, 2):
        monkeypatch.setattr(threads, "workers", lambda count=count: count)
        np.testing.assert_array_equal(seed_mapper.map_batch(reference_motion).q_slave, stream)


def test_chunk_starts_are_rows_outside_every_band(seed_mapper, reference_motion):
    """``first_free_row`` against another computation: the gauge of each pair's
    :class:`RadialTransition` (not the pipeline's gauge cells) at the master tips by Pinocchio
    FK. A row is in a band where, for some pair, both tips' gauges are below s (then f_T and
    f_F, hence k, are above 0); rows within 1e-9 of that edge are left undecided."""
    q_all = reference_motion
    kin = seed_mapper.master

    def tips(role):
        chain = kin.finger(role)
        return np.array([chain.tip_pose(q[kin.slices[role]])[1] for q in q_all])

    thumb = tips("thumb")
    margin = np.full(len(q_all), np.inf)  # < 0: in a band
    for p in seed_mapper.pair_runtimes:
        t = p.transition
        sigma = np.maximum(t.gauge(thumb), t.gauge(tips(p.master_finger)))
        margin = np.minimum(margin, sigma - t.scale)
    packed, params = seed_mapper._packed, seed_mapper._params_track
    moved = 0
    for start in range(0, len(q_all), 40):
        row = pipeline.first_free_row(packed.ints, packed.floats, params, q_all, start, len(q_all))
        if row < len(q_all):
            assert margin[row] > -1e-9, (start, row)
        assert (margin[start:row] < 1e-9).all(), (start, row)
        moved += row > start
    assert moved > 3  # some starts were inside a band


@pytest.mark.parametrize(
    ("value", "problem"),
    [(-1, "whole number from 0 to 50"), (2.5, "whole number"), (51, "0 to 50"), ("x", "number")],
)
def test_bad_pinch_rounds_is_one_clear_line(write_yaml, seed_pair, value, problem):
    import yaml

    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE

    doc = yaml.safe_load(DEFAULT_PAIR_FILE.read_text())
    doc["master"] = str(DEFAULT_PAIR_FILE.parent / doc["master"])
    doc["slave"] = str(DEFAULT_PAIR_FILE.parent / doc["slave"])
    doc["mapping"]["pinch_rounds"] = value
    with pytest.raises(HhmError, match=rf"mapping\.pinch_rounds.*{problem}"):
        load_pair(write_yaml("pair.yaml", doc))


@pytest.mark.xdist_group("seed_pinches")
def test_every_joint_stays_within_five_times_the_master_step_on_fifty_judged_pinches(
    seed_build, seed_pair, seed_mapper, judged_motions
):
    """The seed pair's fingers, held by their orientation weight (1e-2), move at most 5x the
    master's largest step on every frame of the 50 generated pinches of seeds 3000-3049 (chose
    nothing; docs/mapping.md, "The seed pair's settings"), and every pinch closes to 0.5 mm.
    With the default weight the same fingers swing past 5x (the ring abduction 37 deg in one
    frame on seed 3009), so the bound is the weight's doing. The thumb is within 5x too since
    the little pair has its own band (s = 2.6, chosen on other seeds: docs/mapping.md, "A
    wider band for one pair"); with 2.2 it stepped 5.44x on seed 3038, a little pinch."""
    outcomes = evaluate_pinches(seed_mapper, FIFTY, motions=judged_motions)
    fingers = [r for r in seed_mapper.slave.slices if r != "thumb"]
    assert max(max(o.step_ratio[r] for r in fingers) for o in outcomes) <= 5.0
    assert max(o.step_ratio["thumb"] for o in outcomes) <= 5.0
    assert max(o.gap_mm for o in outcomes) <= 0.5
    light = _variant(
        seed_build, seed_pair, orientation_weight=1e-4, thumb_orientation_weight=None,
        pinch_rounds=1,
    )  # fmt: skip
    before = evaluate_pinches(light, FIFTY[:20], motions=judged_motions[:20])
    assert max(max(o.step_ratio[r] for r in fingers) for o in before) > 5.0
