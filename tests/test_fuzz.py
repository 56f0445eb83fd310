"""Property tests (hypothesis) of the three readers of untrusted bytes: the joint CSV reader,
the hand-file loader and the service's codecs. Whatever the input, the outcome is a value or
the project's own one-line error, never another exception, a NaN or a partial message."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hhm_cli.errors import HandFileError, HhmError, TransportError
from hhm_cli.io.codecs import ENCODINGS, DecodeError, JointMessage, decode, encode
from hhm_cli.io.csvio import JointCsvReader
from hhm_cli.model.hand_file import load_hand

NAMES = ("a", "b", "c")
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _read_all(data: bytes) -> list[np.ndarray]:
    reader = JointCsvReader(io.BytesIO(data), "<fuzz>", NAMES)
    return [row.values for row in reader.rows()]


@FUZZ
@given(st.binary(max_size=2000))
def test_csv_reader_on_random_bytes(data):
    try:
        rows = _read_all(b"a,b,c\n" + data)
    except HhmError as exc:
        assert str(exc).startswith("<fuzz>: ") and "\n" not in str(exc)
        return
    assert all(r.shape == (3,) and np.isfinite(r).all() for r in rows)


cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet="0123456789.-+eE ,\"'\r\n\x00x", max_size=12),
)


@FUZZ
@given(st.lists(st.lists(cells, min_size=0, max_size=5), max_size=20), st.booleans())
def test_csv_reader_on_csv_like_rows(rows, bom):
    text = "a,b,c\n" + "\n".join(",".join(r) for r in rows) + "\n"
    data = ("\ufeff" if bom else "").encode() + text.encode()
    try:
        out = _read_all(data)
    except HhmError as exc:
        assert "line " in str(exc) and "\n" not in str(exc)
        return
    assert all(np.isfinite(r).all() for r in out)


@FUZZ
@given(st.lists(st.tuples(*[st.floats(-10, 10)] * 3), min_size=1, max_size=20))
def test_csv_reader_round_trips_numbers(rows):
    text = "c,a,b\n" + "".join(f"{z!r},{x!r},{y!r}\n" for x, y, z in rows)
    np.testing.assert_array_equal(np.array(_read_all(text.encode())), np.array(rows))


yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=20,
)


@pytest.fixture(scope="module")
def hand_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_hands")


@FUZZ
@given(doc=yaml_values)
def test_hand_loader_on_random_documents(hand_dir, doc):
    path = hand_dir / "h.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    with pytest.raises(HandFileError) as info:
        load_hand(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


@pytest.mark.slow
@FUZZ
@given(
    finger=st.integers(0, 4),
    row=st.integers(0, 3),
    column=st.integers(0, 4),
    value=yaml_values,
)
def test_hand_loader_on_mutated_shipped_hand(
    hand_dir, paradigmatic_doc_once, finger, row, column, value
):
    """One cell of a valid hand file replaced by anything: a valid hand or one error line."""
    doc = json.loads(json.dumps(paradigmatic_doc_once))
    doc["fingers"][finger]["dh"]["joints"][row][column] = value
    path = hand_dir / "m.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    try:
        hand = load_hand(path)
    except HandFileError as exc:
        assert "\n" not in str(exc) and f"fingers[{finger}]" in str(exc)
        return
    for f in hand.fingers:
        for j in f.joints:
            assert np.isfinite([j.lower_rad, j.upper_rad]).all() and j.lower_rad <= j.upper_rad


@pytest.fixture(scope="module")
def paradigmatic_doc_once():
    from conftest import HANDS

    return yaml.safe_load((HANDS / "paradigmatic.yaml").read_text())


@FUZZ
@given(form=st.sampled_from(ENCODINGS), payload=st.binary(max_size=600))
def test_codecs_on_random_bytes(form, payload):
    try:
        message = decode(payload, form)
    except DecodeError as exc:
        assert exc.kind in ("undecodable", "non-finite", "wrong-length")
        return
    assert np.isfinite(message.position).all()
    assert 0 <= message.seq < 2**64 or (form == "jointstate" and message.seq == -1)


@FUZZ
@given(
    form=st.sampled_from(ENCODINGS),
    seq=st.integers(0, 2**64 - 1),
    stamp=st.integers(0, 2**63 - 1),
    position=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=30),
)
def test_codecs_round_trip(form, seq, stamp, position):
    names = tuple(f"j{i}" for i in range(len(position)))
    message = JointMessage(seq, stamp, np.array(position), names)
    if form == "jointstate" and stamp >= 2**31 * 10**9:  # int32 seconds: refused, one line
        with pytest.raises(TransportError, match="int32 seconds"):
            encode(message, form)
        return
    back = decode(encode(message, form), form)
    assert back.seq == seq and back.stamp_ns == stamp
    np.testing.assert_array_equal(back.position, message.position)
    assert form == "binary" or back.names == names


@FUZZ
@given(
    doc=st.dictionaries(
        st.sampled_from(["seq", "stamp_ns", "names", "position", "x"]), yaml_values, max_size=5
    )
)
def test_json_codec_on_random_documents(doc):
    try:
        message = decode(json.dumps(doc).encode(), "json")
    except DecodeError:
        return
    assert 0 <= message.seq < 2**64 and np.isfinite(message.position).all()
