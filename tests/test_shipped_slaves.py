"""Issue 11's bounds on every shipped URDF slave, at the settings it ships with: pinches close
to 1 mm by the slave's own forward kinematics, on generated pinches whose seeds chose nothing
(5300-5303; the settings were chosen on seeds 800-819) and at the tips-to-tips motion's
contacts; the output within the limits, the stream equal to the batch, the URDF's mimic
relations kept (read here from the URDF itself).

The step bound (no slave joint moves more than 5x the largest master joint step of the frame)
is asserted on the same generated pinches, and on dev seeds where a mechanism once broke it
(regression tests below); docs/mapping.md, "Every shipped slave", has it on 30 more seeds."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import HANDS

from hhm_cli.evaluation.motion import pinch_motion, tips_to_tips
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.pair_file import load_pair

PAIRS = (
    "paradigmatic_allegro",
    "paradigmatic_allegro_left",
    "paradigmatic_ability_fitted",
    "paradigmatic_g1_dex3",
    "paradigmatic_shadow",
)
SEEDS = range(5300, 5304)
CONTACTS = {"index": 100, "middle": 300, "ring": 500, "little": 700}
GAP_M = 1e-3
STEP_BOUND = 5.0


@pytest.fixture(scope="module", params=PAIRS)
def shipped(request, shared_build):
    path = HANDS / f"{request.param}.yaml"
    return HybridMapper(shared_build(path).artifact, load_pair(path))


def _gap_m(mapper: HybridMapper, q_slave: np.ndarray, finger: str) -> float:
    kin = mapper.slave
    tips = [kin.finger(r).tip_pose(q_slave[kin.slices[r]])[1] for r in ("thumb", finger)]
    return float(np.linalg.norm(tips[0] - tips[1]))


def test_generated_pinches_close_within_a_millimetre_within_the_step_bound(shipped):
    paired = tuple(p.master_finger for p in shipped.pair_runtimes)
    slave_of = {m: s for s, m in shipped.pair.finger_map.items()}
    for seed in SEEDS:
        motion = pinch_motion(shipped.master, np.random.default_rng(seed), fingers=paired)
        batch = shipped.map_batch(motion.q)
        row = motion.contact_rows[0]
        finger = slave_of[motion.fingers_at(0)[0]]
        assert _gap_m(shipped, batch.q_slave[row], finger) < GAP_M, (seed, finger)
        assert (batch.q_slave >= shipped.slave.lower_rad).all()
        assert (batch.q_slave <= shipped.slave.upper_rad).all()
        master_step = np.abs(np.diff(motion.q, axis=0)).max(axis=1)
        slave_step = np.abs(np.diff(batch.q_slave, axis=0)).max(axis=1)
        moving = master_step > 1e-9
        ratio = (slave_step[moving] / master_step[moving]).max()
        assert ratio <= STEP_BOUND, (seed, ratio)
        shipped.reset()  # the stream path gives the batch's answer on every motion
        stream = np.array([shipped.map(q).q_slave for q in motion.q])
        shipped.reset()
        np.testing.assert_allclose(stream, batch.q_slave, rtol=0, atol=1e-6, err_msg=str(seed))


def test_the_tips_to_tips_contacts_close_where_the_pair_exists(shipped):
    """Each slave finger whose pair was built closes its tips-to-tips contact to 1 mm (the
    master's own tips there are within 0.5 mm, but for the little finger's 2.75 mm); a pair
    left out is one the build's exact test found the tips cannot make."""
    q = shipped.map_batch(tips_to_tips(801).q).q_slave
    checked = []
    for s_role, m_role in shipped.pair.finger_map.items():
        if s_role == "thumb" or m_role not in CONTACTS:
            continue
        if s_role not in shipped.pair_fingers:
            continue
        gap = _gap_m(shipped, q[CONTACTS[m_role]], s_role)
        allowed = GAP_M + (2.75e-3 if m_role == "little" else 0.0)
        assert gap < allowed, (s_role, gap)
        checked.append(s_role)
    assert len(checked) >= 2, checked  # every shipped slave has at least two built pairs


def test_the_urdf_mimic_relations_hold_in_the_output(shipped):
    """Every ``<mimic>`` of the slave's URDF, read here with ElementTree, holds in the full
    output (followers computed from their drivers) to 1e-9 rad. (The Ability's URDF names its
    drivers without the hand's prefix, "index_q1" for "Right_index_q1"; its hand file's
    couplings fix that. This test finds the driver from the URDF's own tree instead: the
    joint whose child link is the follower's parent link, and which the mimic's name ends.)"""
    models = {f.chain.model_path for f in shipped.pair.slave.fingers}
    (model,) = models  # each shipped slave is one model file
    assert model.suffix == ".urdf"
    motion = pinch_motion(shipped.master, np.random.default_rng(SEEDS[0]))
    full = shipped.output_joints(shipped.map_batch(motion.q).q_slave)
    col = {n: i for i, n in enumerate(shipped.output_joint_names())}
    checked = 0
    joints = list(ET.parse(model).getroot().iter("joint"))
    into = {j.find("child").get("link"): j.get("name") for j in joints}
    for joint in joints:
        mimic, name = joint.find("mimic"), joint.get("name")
        if mimic is None or name not in col:
            continue
        driver = mimic.get("joint")
        if driver not in col:  # a name the URDF does not hold: its tree says which joint
            upstream = into[joint.find("parent").get("link")]
            assert upstream.endswith(driver), (name, driver, upstream)
            driver = upstream
        mult = float(mimic.get("multiplier", 1.0))
        off = float(mimic.get("offset", 0.0))
        expected = mult * full[:, col[driver]] + off
        np.testing.assert_allclose(full[:, col[name]], expected, atol=1e-9)
        checked += 1
    has_mimics = shipped.slave.joint_names != shipped.output_joint_names()
    assert checked > 0 or not has_mimics


@pytest.mark.parametrize(
    ("pair", "settings"),
    [
        ("paradigmatic_allegro", "allegro"),
        ("paradigmatic_ability_fitted", "ability"),
        ("paradigmatic_g1_dex3", "g1_dex3"),
        ("paradigmatic_shadow", "shadow"),
    ],
)
def test_each_shipped_pair_carries_its_settings_file_verbatim(pair, settings):
    """The pair files are ``hhm pair init … --settings hands/settings/X.yaml`` output: their
    build and mapping sections are the settings file's text (a hand edit of one without the
    other would leave the thumb fitted to another band)."""
    text = (HANDS / "settings" / f"{settings}.yaml").read_text()
    assert text.rstrip("\n") in (HANDS / f"{pair}.yaml").read_text()


def test_the_g1_pull_onto_its_thin_hull_keeps_a_pinch_within_the_step_bound(shared_build):
    """Regression (docs/mapping.md, "Pulling onto the slave hull"): on the G1 Dex3's pinch
    seed 805, where a target pulled *radially* onto its thin contact hull stepped 2.7 mm for
    a 0.19 mm step of the unpulled one and the index followed at 9.5x the master's step, the
    nearest-point pull keeps every slave joint within the issue's 5x bound (the bound is the
    issue's, not chosen on this seed), the pinch still closed to 1 mm."""
    from hhm_cli.evaluation.pinches import evaluate_pinches

    path = HANDS / "paradigmatic_g1_dex3.yaml"
    mapper = HybridMapper(shared_build(path).artifact, load_pair(path))
    assert mapper.pair.mapping.pull_into_slave_hull
    (outcome,) = evaluate_pinches(mapper, [805])
    assert outcome.worst_step_ratio <= 5.0, outcome.step_ratio
    assert outcome.gap_mm < 1.0


def test_the_shadow_does_not_creep_where_the_master_turns_round(shared_build):
    """Regression (tests/test_ik_limits.py): on the Shadow's pinch seed 6075 the tracked
    solves, with joints at their limits, had crept off the answers a fresh start gives (up to
    0.019 rad, from row 151 on), and jumped back at the contact row where the master turns
    round: the middle finger's MFJ4 171x the master's step there. With the weighted solve
    holding every joint its step pushes outward, every slave joint stays within the issue's
    5x bound (the bound is the issue's, not chosen on this seed) and the tracked answer is the
    fresh one."""
    from hhm_cli.evaluation.pinches import draw_pinches, evaluate_pinches

    path = HANDS / "paradigmatic_shadow.yaml"
    mapper = HybridMapper(shared_build(path).artifact, load_pair(path))
    motions = draw_pinches(mapper, [6075])
    (outcome,) = evaluate_pinches(mapper, [6075], motions=motions)
    assert outcome.worst_step_ratio <= 5.0, outcome.step_ratio
    assert outcome.gap_mm < 1.0
    rows = slice(150, 250)  # the band about the contact at row 200
    tracked = mapper.map_batch(motions[0].q).q_slave[rows]
    fresh = mapper.map_batch(motions[0].q, independent=True).q_slave[rows]
    assert np.abs(tracked - fresh).max() < 1e-6


def test_the_seed_pairs_little_band_is_its_own_and_keeps_a_little_pinch_within_the_bound(
    seed_build, seed_pair
):
    """The seed pair's little pair has its own s (2.6, the others 2.2: docs/mapping.md, "A
    wider band for one pair"). At run time its transition is 0 on its own H_s and linear
    along each ray from g in between, f = (2.6 - t) / 1.6 at t times a hull vertex's offset,
    where the others' s would already give 0. Regression: on the little pinch of seed 6064,
    where with 2.2 the thumb crossed the band at 5.08x the master's step, every slave joint
    stays within the issue's 5x bound (the bound is the issue's; seed 6064 was one of the dev
    seeds that chose 2.6) and the pinch still closes."""
    from hhm_cli.evaluation.pinches import evaluate_pinches

    mapper = HybridMapper(seed_build.artifact, seed_pair)
    by_finger = {p.finger: p for p in mapper.pair_runtimes}
    little = by_finger["little"].transition
    side = seed_build.artifact.pair("little").master
    offsets = side.hull.vertices_m - side.centroid_m
    for t in (2.3, 2.4, 2.5):
        f = little.value(side.centroid_m + t * offsets)
        np.testing.assert_allclose(f, (2.6 - t) / 1.6, atol=1e-9)
    index = by_finger["index"].transition
    offsets = seed_build.artifact.pair("index").master.hull.vertices_m
    offsets = offsets - seed_build.artifact.pair("index").master.centroid_m
    centroid = seed_build.artifact.pair("index").master.centroid_m
    np.testing.assert_allclose(index.value(centroid + 2.3 * offsets), 0.0, atol=1e-12)
    (outcome,) = evaluate_pinches(mapper, [6064])
    assert outcome.worst_step_ratio <= 5.0, outcome.step_ratio
    assert outcome.gap_mm < 1.0
