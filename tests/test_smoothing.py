"""The keypoint fit's smoothing (``--smooth``, hhm_cli/fitting/tracking.py): each test checks
it against something it does not compute itself: a textbook linear Kalman filter, the
exactness of a constant-velocity model on a steady motion, the issue's step bound on the
authors' motion (the filter's acceleration was chosen on generated pinch motions, seeds
9001-9020, never on this motion or these noise seeds)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import HANDS
from test_keypoints import keypoints_of

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.fit import FitOptions, KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS
from hhm_cli.fitting.tracking import Smoothing, smoothing_from

LAYOUT = LAYOUTS["mediapipe"]
EXACT = FitOptions.exact()
"""The filter and the touch rule are tested on keypoints of the master itself: fitted as they
are, within the model's limits."""


@pytest.fixture(scope="module")
def master():
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    return build_hand(load_hand(HANDS / "paradigmatic.yaml"))


def _interior_pose(master) -> np.ndarray:
    """A pose well inside every limit (no bound is active in the fit)."""
    return master.lower_rad + 0.45 * (master.upper_rad - master.lower_rad)


def test_a_steady_motion_is_followed_without_lag_when_the_stamps_say_the_time(master):
    """A constant-velocity model is exact on a joint motion at constant speed: clean
    keypoints of one, at irregular times, are followed to 1e-6 rad once the start has
    settled, given their stamps. The same frames taken as evenly spaced are not (the time
    step is what carries the speed from frame to frame)."""
    rng = np.random.default_rng(5)
    start = _interior_pose(master)
    times = np.cumsum(rng.uniform(0.5, 1.5, 240) / 60.0)  # about 4 s at 60 Hz, uneven
    span = master.upper_rad - master.lower_rad
    speed = rng.uniform(-0.4, 0.4, len(start)) * span / times[-1]  # stays inside the limits
    q = start + speed * times[:, None]
    frames = [keypoints_of(master, x, LAYOUT) for x in q]
    smoothing = Smoothing(0.002, rate_hz=60.0)
    stamped = KeypointFitter(master, LAYOUT, smoothing=smoothing, options=EXACT)
    got = np.array([stamped.fit(f, i, time_s=t).q for i, (f, t) in enumerate(zip(frames, times))])
    assert np.abs(got[-20:] - q[-20:]).max() < 1e-6
    even = KeypointFitter(master, LAYOUT, smoothing=smoothing, options=EXACT)
    flat = np.array([even.fit(f, i).q for i, f in enumerate(frames)])
    assert np.abs(flat[-20:] - q[-20:]).max() > 1e-4


def test_the_filter_is_a_kalman_filter(master):
    """In the regime where the keypoints are linear in the joints (motions of 3 mrad, noise
    of 0.1 mm), the fit's filter gives the estimates of a textbook linear Kalman filter on
    the keypoints (gain P H^T (H P H^T + R)^-1, the model and start stated in
    hhm_cli/fitting/tracking.py), built here from finite differences of the numpy FK."""
    from hhm_cli.fitting import tracking

    noise, dt, accel = 1e-4, 1.0 / 60.0, tracking.ACCEL_RAD_S2
    rng = np.random.default_rng(21)
    centre = _interior_pose(master)
    n_frames = 90
    t = np.arange(n_frames) * dt
    phase = rng.uniform(0, 2 * np.pi, len(centre))
    truth = centre + 0.003 * np.sin(2 * np.pi * 1.5 * t[:, None] + phase)
    clean = np.array([keypoints_of(master, x, LAYOUT) for x in truth])
    fitter = KeypointFitter(master, LAYOUT, smoothing=Smoothing(noise, accel, 60.0), options=EXACT)
    rows = fitter.finger_rows
    palm = set(fitter.palm_rows)
    moving = [r for r in range(clean.shape[1]) if r not in palm]
    observed = clean.copy()
    observed[:, moving] += rng.normal(0.0, noise, (n_frames, len(moving), 3))  # the palm exact
    got = np.array([fitter.fit(f, i).q for i, f in enumerate(observed)])

    base = keypoints_of(master, centre, LAYOUT)
    worst, spread = 0.0, 0.0
    for role in fitter.roles:
        cols = master.slices[role]
        n = len(centre[cols])
        pts = rows[role][1:]  # the base does not move with the finger's joints
        weight = np.ones(len(pts))
        weight[-1] = 2.0  # the fit's tip weight: that keypoint's noise is taken as half
        r_diag = np.repeat((noise / weight) ** 2, 3)

        def h(x, cols=cols, pts=pts):
            full = centre.copy()
            full[cols] = x
            return keypoints_of(master, full, LAYOUT)[pts].ravel()

        jac = np.empty((3 * len(pts), n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1e-7
            jac[:, j] = (h(centre[cols] + e) - h(centre[cols] - e)) / 2e-7
        offset = base[pts].ravel() - jac @ centre[cols]
        # start: the first frame's least squares, spread as in
        # tracking.ConstantVelocityTracker.start
        info = jac.T @ (jac / r_diag[:, None])
        z0 = observed[0, pts].ravel() - offset
        x = np.concatenate([np.linalg.solve(info, jac.T @ (z0 / r_diag)), np.zeros(n)])
        p = np.zeros((2 * n, 2 * n))
        p[:n, :n] = np.linalg.inv(info + np.eye(n) / tracking.START_SPREAD_RAD**2)
        p[n:, n:] = tracking.START_SPEED_RAD_S**2 * np.eye(n)
        f = np.block([[np.eye(n), dt * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
        g = np.concatenate([np.full(n, dt**2 / 2), np.full(n, dt)])
        q_noise = accel**2 * np.outer(g, g) * np.block([[np.eye(n)] * 2] * 2)
        big_h = np.hstack([jac, np.zeros_like(jac)])
        estimates = [x[:n].copy()]
        for k in range(1, n_frames):
            x, p = f @ x, f @ p @ f.T + q_noise
            s = big_h @ p @ big_h.T + np.diag(r_diag)
            gain = p @ big_h.T @ np.linalg.inv(s)
            x = x + gain @ (observed[k, pts].ravel() - offset - big_h @ x)
            p = (np.eye(2 * n) - gain @ big_h) @ p
            estimates.append(x[:n].copy())
        kf = np.array(estimates)
        worst = max(worst, float(np.abs(got[1:, cols] - kf[1:]).max()))
        spread = max(spread, float(np.abs(kf[1:] - truth[1:, cols]).max()))
    assert spread > 1e-3  # the noise moves the estimates by milliradians ...
    assert worst < 0.02 * spread  # ... and the two filters agree to a fiftieth of that


@pytest.mark.parametrize("seed", [11])
def test_smoothing_keeps_the_slave_steps_within_five_times_the_noise_free_ones(
    master, seed_mapper, seed
):
    """Issue 13: the authors' motion (within the master limits, taken as 60 Hz), its keypoints
    with 2 mm Gaussian noise on every coordinate: with ``--smooth 2`` the largest slave step
    is within 5x that of the noise-free joints; fitted frame by frame it is not (so the bound
    is the smoothing's doing)."""
    from hhm_cli.evaluation.motion import tips_to_tips

    q = np.clip(tips_to_tips(801).q, master.lower_rad, master.upper_rad)
    clean = np.array([keypoints_of(master, x, LAYOUT) for x in q])
    noisy = clean + np.random.default_rng(seed).normal(0.0, 0.002, clean.shape)

    def largest_slave_step(fitter):
        fitted = np.array([fitter.fit(f, i).q for i, f in enumerate(noisy)])
        seed_mapper.reset()
        out = seed_mapper.map_batch(fitted).q_slave
        return np.abs(np.diff(out, axis=0)).max()

    seed_mapper.reset()
    noise_free = np.abs(np.diff(seed_mapper.map_batch(q).q_slave, axis=0)).max()
    smooth = largest_slave_step(
        KeypointFitter(master, LAYOUT, smoothing=Smoothing(0.002, rate_hz=60.0), options=EXACT)
    )
    plain = largest_slave_step(KeypointFitter(master, LAYOUT, options=EXACT))
    assert smooth <= 5.0 * noise_free < plain, (smooth / noise_free, plain / noise_free)


def test_smoothing_options_are_checked_and_reach_the_fit(master, tmp_path):
    """`hhm fit --smooth MM --rate HZ` gives the library's smoothed fit frame for frame; values
    out of range, and --rate without --smooth, are one line and exit 2."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    rng = np.random.default_rng(3)
    q = _interior_pose(master) + 0.2 * np.sin(np.linspace(0, 3, 40))[:, None]
    frames = np.array([keypoints_of(master, x, LAYOUT) for x in q])
    frames += rng.normal(0.0, 0.002, frames.shape)
    src = tmp_path / "kp.csv"
    lines = [",".join(LAYOUT.columns())]
    lines += [",".join(f"{v:.17g}" for v in f.ravel()) for f in frames]
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "q.csv"
    runner = CliRunner()
    res = runner.invoke(
        app, ["fit", str(src), "--fit", "exact", "--smooth", "2", "--rate", "60", "-o", str(out)]
    )
    assert res.exit_code == 0, res.output
    fitter = KeypointFitter(master, LAYOUT, smoothing=Smoothing(0.002, rate_hz=60.0), options=EXACT)
    expected = np.array([fitter.fit(f, i).q for i, f in enumerate(frames)])
    # 1e-7: the file's rows are 1/60 s apart by their line numbers, and the fit's stopping
    # rule turns that last-digit difference in the time step into up to 1e-8 rad
    assert np.abs(np.loadtxt(out, delimiter=",", skiprows=1) - expected).max() < 1e-7
    plain = KeypointFitter(master, LAYOUT, options=EXACT)
    unsmoothed = np.array([plain.fit(f, i).q for i, f in enumerate(frames)])
    assert np.abs(expected - unsmoothed).max() > 1e-3
    res = runner.invoke(
        app,
        [
            "fit",
            str(src),
            "--fit",
            "exact",
            "--smooth",
            "2",
            "--rate",
            "60",
            "--no-touch",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    apart = KeypointFitter(
        master, LAYOUT, smoothing=Smoothing(0.002, rate_hz=60.0, touch=False), options=EXACT
    )
    expected = np.array([apart.fit(f, i).q for i, f in enumerate(frames)])
    assert np.abs(np.loadtxt(out, delimiter=",", skiprows=1) - expected).max() < 1e-7
    for args, needle in (
        (["--smooth", "-1"], "--smooth -1 mm"),
        (["--smooth", "2", "--rate", "0"], "--rate 0 Hz"),
        (["--smooth", "2", "--smooth-accel", "nan"], "--smooth-accel nan"),
        (["--rate", "60"], "need --smooth"),
        (["--no-touch"], "need --smooth"),
    ):
        res = runner.invoke(app, ["fit", str(src), *args])
        assert res.exit_code == 2 and needle in res.output, (args, res.output)
        assert "Traceback" not in res.output
    with pytest.raises(InputDataError, match="expected"):
        smoothing_from(100.0)


@pytest.mark.parametrize("seed", [12])
def test_a_smoothed_30hz_stream_with_dropped_and_lost_frames_has_no_jump(master, seed_mapper, seed):
    """Issue 13's dropout bound with smoothing on: the authors' motion as a 30 Hz stream with
    stamps (every other frame, 2 mm noise), 5 % of frames never sent and 5 % missing a keypoint
    (rejected by the fit, which then keeps its state). Across every gap the output moves no
    more per period than the uninterrupted stream's largest step per period (measured on seeds
    11-12: 0.20-0.23 against 0.38-0.42 rad). Unlike the plain fit, the output is not the
    uninterrupted stream's: a filter's answer depends on the frames it saw (up to 0.3 rad
    apart here, the weakly seen thumb_1 most)."""
    from hhm_cli.evaluation.motion import tips_to_tips

    q = tips_to_tips(801).q[::2]
    rng = np.random.default_rng(seed)
    frames = np.array([keypoints_of(master, x, LAYOUT) for x in q])
    frames += rng.normal(0.0, 0.002, frames.shape)
    stamps = np.arange(len(q)) / 30.0
    drop = rng.random(len(q)) < 0.05
    lost = ~drop & (rng.random(len(q)) < 0.05)
    drop[:2] = lost[:2] = False

    def stream(skip_dropped):
        fitter = KeypointFitter(
            master, LAYOUT, smoothing=Smoothing(0.002, rate_hz=30.0), options=EXACT
        )
        seed_mapper.reset()
        out = {}
        for i, (f, t) in enumerate(zip(frames, stamps)):
            if skip_dropped and drop[i]:
                continue
            if skip_dropped and lost[i]:
                f = f.copy()
                f[rng.integers(len(f))] = np.nan
            try:
                fitted = fitter.fit(f, i, time_s=t)
            except InputDataError:
                assert skip_dropped and lost[i]
                continue
            out[i] = seed_mapper.map(fitted.q).q_slave
        return out

    full = stream(False)
    got = stream(True)
    assert len(got) == len(q) - drop.sum() - lost.sum() and drop.sum() and lost.sum()
    worst_full = max(np.abs(full[i + 1] - full[i]).max() for i in range(len(q) - 1))
    rows = sorted(got)
    per_period = [
        np.abs(got[b] - got[a]).max() / (b - a) for a, b in itertools.pairwise(rows) if b - a > 1
    ]
    assert per_period and max(per_period) <= worst_full


def test_warm_up_compiles_every_step_a_stream_takes(tmp_path):
    """A live service warms its fitters before frame 0; with smoothing the filter's compiled
    steps first run on a stream's second frame, so a warm-up of one frame left them to compile
    inside the service (seconds, and the frames queued meanwhile dropped). In a fresh process,
    after ``warm_up`` every compiled step of the filter has a signature, and the fitter has
    forgotten the warm-up frames."""
    import subprocess
    import sys

    code = (
        f"HAND_FILE = {str(HANDS / 'paradigmatic.yaml')!r}\n"
        + """
from hhm_cli.fitting import tracking
from hhm_cli.fitting.fit import KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS
from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.kinematics import build_hand

fitter = KeypointFitter(
    build_hand(load_hand(HAND_FILE)), LAYOUTS["mediapipe"],
    smoothing=tracking.Smoothing(0.002),
)
fitter.warm_up()
steps = (tracking._predict, tracking._update, tracking._observe)
assert all(step.signatures for step in steps), [bool(s.signatures) for s in steps]
assert not any(t.started for t in fitter._trackers)
print("ok")
"""
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
