from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from bus.codec import decode, encode
from bus.errors import CodecError
from bus.messages import (
    CartesianMove,
    MoveOutcome,
    MoveStatus,
    RgbdFrame,
    TreeSnapshot,
    Wrench,
)

dtypes = st.sampled_from(["<f4", ">f4", "<f8", "<i4", ">i2", "|u1", "<u2", "?"])


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(
    arr=dtypes.flatmap(lambda d: hnp.arrays(np.dtype(d), hnp.array_shapes(max_dims=3, max_side=6)))
)
def test_any_array_round_trips_with_dtype_and_shape(arr: np.ndarray) -> None:
    snap = TreeSnapshot(tick=1, data={"a": arr})
    back = decode(encode(snap), TreeSnapshot)
    out = back.data["a"]
    assert out.shape == arr.shape
    assert out.dtype.newbyteorder("=") == arr.dtype.newbyteorder("=")
    np.testing.assert_array_equal(out, arr)


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(
    h=st.integers(1, 8),
    w=st.integers(1, 8),
    stamp=st.floats(allow_nan=False, allow_infinity=False),
    with_labels=st.booleans(),
    frame_id=st.text(max_size=10),
)
def test_frame_round_trip(h: int, w: int, stamp: float, with_labels: bool, frame_id: str) -> None:
    rng = np.random.default_rng(h * 31 + w)
    frame = RgbdFrame(
        rgb=rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
        depth=rng.random((h, w), dtype=np.float32),
        K=np.eye(3),
        T_world_cam=np.eye(4),
        stamp_s=stamp,
        labels=rng.integers(0, 5, (h, w)).astype(np.int32) if with_labels else None,
        frame_id=frame_id,
    )
    back = decode(encode(frame), RgbdFrame)
    np.testing.assert_array_equal(back.rgb, frame.rgb)
    np.testing.assert_array_equal(back.depth, frame.depth)
    assert back.stamp_s == stamp and back.frame_id == frame_id
    assert (back.labels is None) == (not with_labels)


def test_nested_messages_enums_and_optionals() -> None:
    out = MoveOutcome(MoveStatus.CONTACT, "hit", Wrench(np.ones(3), np.zeros(3), 2.0))
    back = decode(encode(out), MoveOutcome)
    assert back.status is MoveStatus.CONTACT and back.wrench is not None
    np.testing.assert_array_equal(back.wrench.force_N, np.ones(3))
    act = DialogAct(
        ActKind.ASSERT_RESEGMENT,
        ObjectRef(color="yellow"),
        nobjects=2,
        relation=Relation.NEXT_TO,
        speaker="user",
    )
    assert decode(encode(act), DialogAct) == act


def _frame_payload() -> bytes:
    return encode(
        RgbdFrame(np.zeros((2, 2, 3), np.uint8), np.zeros((2, 2), np.float32), np.eye(3), np.eye(4))
    )


@pytest.mark.parametrize(
    "mutate",
    [
        lambda b: b[:3],
        lambda b: b"XXXX" + b[4:],
        lambda b: b[:4] + struct.pack("<H", 99) + b[6:],
        lambda b: b[:6] + struct.pack("<I", 10**9) + b[10:],
        lambda b: b[:10] + b"]" + b[11:],
        lambda b: b[:-5],
        lambda b: b.replace(b'"RgbdFrame"', b'"NoSuchMsg"'),
        lambda b: b.replace(b'"<f4"', b'"<f8"'),
        lambda b: b.replace(b'"|O"', b'"|O"').replace(b'"|u1"', b'"|O8"'),
    ],
)
def test_malformed_payloads_raise_codec_error(mutate) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(CodecError):
        decode(mutate(_frame_payload()))


def test_shape_validation_is_a_codec_error_on_decode() -> None:
    good = _frame_payload()
    bad = good.replace(b"[2,2,3]", b"[4,1,3]")
    with pytest.raises(CodecError, match="depth must have shape"):
        decode(bad)


def test_wrong_expected_type() -> None:
    with pytest.raises(CodecError, match="expected a CartesianMove"):
        decode(_frame_payload(), CartesianMove)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_raise_anything_but_codec_error(data: bytes) -> None:
    try:
        decode(b"ISGB\x01\x00" + data)
    except CodecError:
        pass


def test_no_pickle_objects() -> None:
    with pytest.raises(CodecError):
        encode(TreeSnapshot(tick=1, data={"x": object()}))
    with pytest.raises(CodecError):
        encode(TreeSnapshot(tick=1, data={"x": np.array([object()])}))
