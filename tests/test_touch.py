"""A touch stays a touch (hhm_cli/fitting/touch.py): issue 13's noise bound on the authors'
motion, and the rule's two promises: it closes a touch the limits would open, and it leaves
tips that are apart as fitted. Its three numbers were chosen on generated pinch motions
(seeds 9001-9020); the authors' motion and the noise seeds here chose nothing."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HANDS
from test_keypoints import keypoints_of

from hhm_cli.evaluation.metrics import tip_distance_m
from hhm_cli.fitting.fit import FitOptions, KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS
from hhm_cli.fitting.touch import touch_probability
from hhm_cli.fitting.tracking import Smoothing

LAYOUT = LAYOUTS["mediapipe"]
EXACT = FitOptions.exact()
"""The filter and the touch rule are tested on keypoints of the master itself: fitted as they
are, within the model's limits."""


@pytest.fixture(scope="module")
def master():
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    return build_hand(load_hand(HANDS / "paradigmatic.yaml"))


@pytest.fixture(scope="module")
def authors():
    from hhm_cli.evaluation.motion import tips_to_tips

    return tips_to_tips(801)


@pytest.mark.parametrize("seed", [11, 12])
def test_noisy_keypoints_of_the_authors_motion_meet_the_issue_bound(
    master, authors, seed_mapper, seed
):
    """Issue 13: keypoints of the tips-to-tips motion as recorded (60 Hz), 2 mm Gaussian noise
    on every coordinate, `--smooth 2`: the slave's thumb-finger gap at each of the four
    contact rows is at most 3 mm (by the slave FK), and the largest slave step is within 5x
    that of `hhm map` of the noise-free joints. Without the touch rule a row stays open."""
    clean = np.array([keypoints_of(master, x, LAYOUT) for x in authors.q])
    noisy = clean + np.random.default_rng(seed).normal(0.0, 0.002, clean.shape)
    seed_mapper.reset()
    noise_free_step = np.abs(np.diff(seed_mapper.map_batch(authors.q).q_slave, axis=0)).max()

    def slave(touch):
        fitter = KeypointFitter(
            master, LAYOUT, smoothing=Smoothing(0.002, rate_hz=60.0, touch=touch), options=EXACT
        )
        fitted = np.array([fitter.fit(f, i).q for i, f in enumerate(noisy)])
        assert (fitted >= master.lower_rad).all() and (fitted <= master.upper_rad).all()
        seed_mapper.reset()
        out = seed_mapper.map_batch(fitted).q_slave
        gaps = [
            tip_distance_m(seed_mapper.slave, out[r : r + 1], authors.fingers_at(n)[0])[0]
            for n, r in enumerate(authors.contact_rows)
        ]
        return np.array(gaps), np.abs(np.diff(out, axis=0)).max()

    gaps, step = slave(True)
    assert gaps.max() <= 3e-3, gaps
    assert step <= 5.0 * noise_free_step, step / noise_free_step
    open_gaps, _ = slave(False)
    assert open_gaps.max() > 3e-3, open_gaps


def test_a_touch_the_limits_would_open_is_kept(master, authors):
    """Row 500 of the authors' motion bends thumb_2 past its limit with the thumb and ring tips
    touching. Its clean keypoints, fitted within the limits: on their own the fitted tips are
    3 mm apart; with the touch rule (0.5 mm noise stated) they touch, the joints still within
    the limits (the gap measured by the master's FK)."""
    rows = range(440, 501)
    frames = [keypoints_of(master, authors.q[r], LAYOUT) for r in rows]

    def last_gap(touch):
        fitter = KeypointFitter(
            master, LAYOUT, smoothing=Smoothing(5e-4, rate_hz=60.0, touch=touch), options=EXACT
        )
        q = [fitter.fit(f, i).q for i, f in enumerate(frames)][-1]
        assert (q >= master.lower_rad).all() and (q <= master.upper_rad).all()
        return tip_distance_m(master, q[None], "ring")[0]

    assert tip_distance_m(master, authors.q[500][None], "ring")[0] < 1e-5  # they touch
    assert last_gap(False) > 3e-3
    assert last_gap(True) < 1e-4


def test_tips_that_are_apart_are_left_as_fitted(master, authors):
    """Where every fingertip is more than 6 noise sigmas from the thumb's (the first 40 rows
    of the authors' motion, measured here), the rule changes nothing: the output equals the
    smoothing's own to the last bit."""
    q = authors.q[:40]
    for finger in ("index", "middle", "ring", "little"):
        assert tip_distance_m(master, q, finger).min() > 6 * 0.002
    rng = np.random.default_rng(4)
    frames = [keypoints_of(master, x, LAYOUT) + rng.normal(0, 2e-4, (21, 3)) for x in q]
    answers = {}
    for touch in (False, True):
        fitter = KeypointFitter(
            master, LAYOUT, smoothing=Smoothing(0.002, touch=touch), options=EXACT
        )
        answers[touch] = np.array([fitter.fit(f, i).q for i, f in enumerate(frames)])
    assert np.array_equal(answers[False], answers[True])


def test_the_touch_probability_is_one_half_at_its_radius_and_negligible_beyond():
    """The logistic of hhm_cli/fitting/touch.py: 1/2 at 4 sigma, falling, below 1e-3 past
    5.5 sigma (the docstrings' 'about 5.5')."""
    sigma = 0.002
    distances = np.linspace(0.0, 0.03, 301)
    p = np.array([touch_probability(d, sigma) for d in distances])
    assert np.all(np.diff(p) <= 0.0) and p[0] > 0.999
    assert touch_probability(4 * sigma, sigma) == pytest.approx(0.5)
    assert touch_probability(5.5 * sigma, sigma) < 1e-3 < touch_probability(5.3 * sigma, sigma)
