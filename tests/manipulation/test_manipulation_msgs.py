"""manipulation/push messages through the codec: the optional scene points."""

from __future__ import annotations

import json

import manip_scene
import numpy as np
import pytest

from bus.codec import decode, encode
from bus.errors import CodecError
from bus.manipulation_msgs import PushRequest

WS = manip_scene.table()


def _request(**kw: object) -> PushRequest:
    return PushRequest(
        workspace_min_world=WS.min_world.copy(),
        workspace_max_world=WS.max_world.copy(),
        target_centroid_world=np.array([0.45, 0.2, 0.04]),
        target_extent_m=np.array([0.06, 0.06, 0.08]),
        **kw,  # type: ignore[arg-type]
    )


def test_scene_points_round_trip_as_float32() -> None:
    rng = np.random.default_rng(0)
    pts = rng.random((500, 3)).astype(np.float32)
    back = decode(encode(_request(scene_points_world=pts)), PushRequest)
    assert back.scene_points_world is not None
    assert back.scene_points_world.dtype == np.float32
    np.testing.assert_array_equal(back.scene_points_world, pts)
    empty = decode(encode(_request(scene_points_world=np.zeros((0, 3), np.float32))))
    assert empty.scene_points_world.shape == (0, 3)


def test_a_request_without_scene_points_still_decodes() -> None:
    back = decode(encode(_request()), PushRequest)
    assert back.scene_points_world is None
    # a sender that does not know the field at all (an older peer) leaves it out
    payload = bytes(encode(_request()))
    magic_len = 4 + 2 + 4  # b"ISGB", u16 codec version, u32 header length
    header_len = int.from_bytes(payload[6:10], "little")
    header = json.loads(payload[magic_len : magic_len + header_len])
    assert "scene_points_world" in header["d"]
    del header["d"]["scene_points_world"]
    raw = json.dumps(header).encode()
    old = payload[:6] + len(raw).to_bytes(4, "little") + raw + payload[magic_len + header_len :]
    assert decode(old, PushRequest).scene_points_world is None


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((10, 2), np.float32), r"scene_points_world must have shape \(\*, 3\)"),
        (np.zeros(30, np.float32), r"scene_points_world must have shape"),
        (np.zeros((10, 3), np.float64), r"scene_points_world must be float32"),
    ],
)
def test_bad_scene_points_are_rejected_by_name(bad: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _request(scene_points_world=bad)
    # built right, then spoiled: the receiving side's decode names the field
    req = _request()
    req.scene_points_world = bad
    with pytest.raises(CodecError, match=match):
        decode(encode(req), PushRequest)
