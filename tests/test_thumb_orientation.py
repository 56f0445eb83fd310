"""The thumb's own orientation weight (``mapping.thumb_orientation_weight``).

The fingers' tip frames agree between the hands where the joint map copies a finger, so a
strong orientation term steadies a finger whose position target lies near its abduction axis;
the thumb's frames need not agree, so its weight is separate. These tests check the wiring
(the thumb solves with its own weight, the fingers with theirs) and the pair file's checks;
what the weights do to the bounds is tested on the shipped pair in test_mapping.py and
test_pinch_rounds.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HANDS

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.motion import pinch_motion
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.kinematics import build_hand
from hhm_cli.model.pair_file import load_pair


def _mapper(seed_build, seed_pair, **mapping) -> HybridMapper:
    spec = dataclasses.replace(seed_pair.mapping, pinch_rounds=0, **mapping)
    return HybridMapper(seed_build.artifact, dataclasses.replace(seed_pair, mapping=spec))


def test_the_thumb_solves_with_its_own_weight(seed_build, seed_pair, reference_motion):
    """In one pass (no pinch rounds) the thumb is solved first, before any finger, so its
    answer depends only on its own weights: with thumb weight A and finger weight B it is the
    thumb of a mapper whose every weight is A, and not that of one whose every weight is B."""
    thumb = list(range(*_thumb_cols(seed_pair)))
    mixed = _mapper(seed_build, seed_pair, orientation_weight=1e-2, thumb_orientation_weight=0.0)
    all_a = _mapper(seed_build, seed_pair, orientation_weight=0.0, thumb_orientation_weight=None)
    all_b = _mapper(seed_build, seed_pair, orientation_weight=1e-2, thumb_orientation_weight=None)
    q_mixed = mixed.map_batch(reference_motion).q_slave
    q_a = all_a.map_batch(reference_motion).q_slave
    q_b = all_b.map_batch(reference_motion).q_slave
    assert np.array_equal(q_mixed[:, thumb], q_a[:, thumb])
    assert np.abs(q_mixed[:, thumb] - q_b[:, thumb]).max() > 1e-3
    fingers = [j for j in range(q_mixed.shape[1]) if j not in thumb]
    assert np.abs(q_mixed[:, fingers] - q_a[:, fingers]).max() > 1e-3  # the fingers' weight acts


def _thumb_cols(pair) -> tuple[int, int]:
    cols = build_hand(pair.slave).slices["thumb"]
    return cols.start, cols.stop


def test_without_it_the_thumb_takes_the_orientation_weight(seed_build, seed_pair):
    """Left out (None), the thumb's weight is the fingers': the output is bit for bit that of
    the same weight given for both."""
    paired = tuple(p.master_finger for p in _mapper(seed_build, seed_pair).pair_runtimes)
    q = pinch_motion(build_hand(seed_pair.master), np.random.default_rng(5), fingers=paired).q
    unset = _mapper(seed_build, seed_pair, orientation_weight=3e-3, thumb_orientation_weight=None)
    same = _mapper(seed_build, seed_pair, orientation_weight=3e-3, thumb_orientation_weight=3e-3)
    assert np.array_equal(unset.map_batch(q).q_slave, same.map_batch(q).q_slave)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("-1.0e-3", r"mapping\.thumb_orientation_weight.*>= 0"),
        ("heavy", r"mapping\.thumb_orientation_weight.*expected a number"),
    ],
)
def test_a_bad_thumb_weight_is_refused_naming_the_key(tmp_path, value, message):
    text = (HANDS / "paradigmatic_ubhand.yaml").read_text()
    text = text.replace("master: paradigmatic.yaml", f"master: {HANDS / 'paradigmatic.yaml'}")
    text = text.replace("slave: ubhand.yaml", f"slave: {HANDS / 'ubhand.yaml'}")
    lines = [ln for ln in text.splitlines() if not ln.startswith("  thumb_orientation_weight:")]
    at = lines.index("mapping:") + 1
    lines.insert(at, f"  thumb_orientation_weight: {value}")
    path = tmp_path / "pair.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(HhmError, match=message):
        load_pair(path)
