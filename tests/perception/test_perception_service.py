"""The perception service: pure handlers, and its keys over zenoh loopback."""

from __future__ import annotations

import numpy as np
import pytest

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from bus.codec import decode, encode
from bus.errors import InputError, RemoteError
from bus.keys import Node
from bus.messages import Empty, RgbdFrame
from bus.node import NodeHandle
from bus.perception_msgs import (
    AnalyseReply,
    AnalyseRequest,
    PushTrackPhase,
    PushTrackReply,
    PushTrackRequest,
    RankReply,
    RankRequest,
    ResegmentCommand,
    ResegmentKind,
    SegmentationMsg,
    SegmentRequest,
)
from bus.rpc import call
from perception.segment import make_segmentation
from perception.service import PerceptionService, run_perception_service
from perception.types import SceneCloud, Segmentation

H, W = 20, 30


def _box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def fake_segment(frame: RgbdFrame) -> Segmentation:
    """A fixed scene (green box, and a yellow segment holding two boxes) for any frame."""
    parts = [
        (_box((-0.20, 0.0, 0.0), (0.06, 0.06, 0.06)), (0.1, 0.7, 0.1), 1),
        (_box((0.05, 0.0, 0.0), (0.05, 0.05, 0.14)), (0.95, 0.85, 0.1), 2),
        (_box((0.11, 0.0, 0.0), (0.05, 0.05, 0.14)), (0.95, 0.85, 0.1), 2),
    ]
    pts = np.concatenate([p for p, _, _ in parts])
    colors = np.concatenate([np.tile(c, (len(p), 1)) for p, c, _ in parts]).astype(np.float32)
    labels = np.concatenate([np.full(len(p), s) for p, _, s in parts]).astype(np.int32)
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    T[:3, 3] = [0.0, -0.8, 0.5]
    pix = np.arange(len(pts), dtype=np.int64) % (H * W)
    cloud = SceneCloud(pts, colors, pix, (H, W), T_world_cam=T)
    return make_segmentation(cloud, labels)


def fixed_rank(seg: Segmentation) -> list[tuple[int, float]]:
    return sorted(((s.id, 0.9 if s.id == 1 else 0.3) for s in seg.segments), key=lambda t: -t[1])


def frame() -> RgbdFrame:
    return RgbdFrame(
        rgb=np.zeros((H, W, 3), np.uint8),
        depth=np.ones((H, W), np.float32),
        K=np.eye(3),
        T_world_cam=np.eye(4),
        frame_id="test",
    )


def test_handlers_segment_rank_resegment() -> None:
    svc = PerceptionService(segment=fake_segment, rank=fixed_rank)
    with pytest.raises(InputError, match="segment first"):
        svc.rank(RankRequest())
    msg = svc.segment(SegmentRequest(frame()))
    assert msg.scene_id == "scene-1" and msg.n_segments == 2
    assert msg.labels.shape == (H, W) and msg.labels.dtype == np.uint16
    assert [s.uncertainty for s in msg.segments] == [0.9, 0.3]
    assert [s.color for s in msg.segments] == ["green", "yellow"]
    rank = svc.rank(RankRequest("scene-1"))
    assert rank.segment_ids == [1, 2] and rank.p_wrong == [0.9, 0.3]
    out = svc.resegment(
        ResegmentCommand(ResegmentKind.SPLIT, segment_id=2, nobjects=2, relation=Relation.NEXT_TO)
    )
    assert out.n_segments == 3
    out = svc.resegment(ResegmentCommand(ResegmentKind.MERGE, segment_id=2, other_id=3))
    assert out.n_segments == 2
    with pytest.raises(InputError, match="no segment 9"):
        svc.resegment(ResegmentCommand(ResegmentKind.SPLIT, segment_id=9))
    with pytest.raises(InputError, match="itself"):
        svc.resegment(ResegmentCommand(ResegmentKind.MERGE, segment_id=1, other_id=1))
    with pytest.raises(InputError, match="unknown scene_id"):
        svc.rank(RankRequest("scene-7"))
    back = decode(encode(out), SegmentationMsg)
    np.testing.assert_array_equal(back.labels, out.labels)


def test_analyse_turns() -> None:
    svc = PerceptionService(segment=fake_segment, rank=fixed_rank)
    svc.segment(SegmentRequest(frame()))
    r = svc.analyse(AnalyseRequest())
    assert [a.kind for a in r.acts] == [ActKind.SCENE, ActKind.CHECK_SCENE] and not r.done
    r = svc.analyse(AnalyseRequest(act=DialogAct(ActKind.ASSERT_SCENE, nobjects=3, speaker="user")))
    assert r.acts[0].kind == ActKind.REQUEST_RESEGMENT and r.acts[0].object == ObjectRef(id=1)
    r = svc.analyse(
        AnalyseRequest(
            act=DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=ObjectRef(color="yellow"),
                nobjects=2,
                relation=Relation.NEXT_TO,
                speaker="user",
            )
        )
    )
    assert [a.kind for a in r.acts] == [ActKind.REQUEST_HOLD, ActKind.SCENE, ActKind.CHECK_SCENE]
    assert r.segmentation.n_segments == 3
    r = svc.analyse(AnalyseRequest(act=DialogAct(ActKind.POS_FEEDBACK, speaker="user")))
    assert r.done and r.acts[0].kind == ActKind.CONFIRM_SCENE
    assert svc.rank(RankRequest()).segment_ids != []


def test_over_zenoh_loopback(sessions) -> None:  # type: ignore[no-untyped-def]
    server_s, client_s = sessions
    svc = PerceptionService(segment=fake_segment, rank=fixed_rank)
    with NodeHandle(server_s, Node.PERCEPTION) as node:
        servers = run_perception_service(node, svc)
        assert len(servers) == 5
        base = "interseg/twin/perception"
        msg = call(client_s, f"{base}/segment", SegmentRequest(frame()), SegmentationMsg, 10.0)
        assert msg.n_segments == 2
        rank = call(client_s, f"{base}/rank", RankRequest(msg.scene_id), RankReply, 10.0)
        assert rank.segment_ids == [1, 2]
        reply = call(client_s, f"{base}/analyse", AnalyseRequest(), AnalyseReply, 10.0)
        assert reply.acts[-1].kind == ActKind.CHECK_SCENE
        # malformed: the wrong message type, and a bad command
        with pytest.raises(RemoteError, match="expected a RankRequest"):
            call(client_s, f"{base}/rank", Empty(), RankReply, 10.0)
        with pytest.raises(RemoteError, match="no segment 5"):
            call(
                client_s,
                f"{base}/resegment",
                ResegmentCommand(ResegmentKind.SPLIT, segment_id=5),
                SegmentationMsg,
                10.0,
            )
        # still serving after the errors
        again = call(client_s, f"{base}/rank", RankRequest(), RankReply, 10.0)
        assert again.segment_ids == [1, 2]
        # push tracking: a session begun, a push that moved nothing, bad requests refused
        from hw.fakes import synthetic_frame

        still = synthetic_frame(160, 120)
        mask = (still.labels == 1).astype(np.uint8)  # type: ignore[union-attr]
        track = f"{base}/push_track"
        begun = call(
            client_s,
            track,
            PushTrackRequest(PushTrackPhase.BEGIN, frame=still, target_mask=mask),
            PushTrackReply,
            30.0,
        )
        assert begun.session_id and begun.mask.shape == (120, 160)
        after = PushTrackRequest(
            PushTrackPhase.AFTER, begun.session_id, still, push_vector_world=np.array([0.1, 0, 0])
        )
        reply = call(client_s, track, after, PushTrackReply, 30.0)
        assert not reply.changed and not reply.verified and reply.pushes == 1
        with pytest.raises(RemoteError, match="not the size"):
            bad = PushTrackRequest(PushTrackPhase.AFTER, begun.session_id, synthetic_frame(64, 48))
            call(client_s, track, bad, PushTrackReply, 30.0)
        with pytest.raises(RemoteError, match="does not fit"):
            bad = PushTrackRequest(PushTrackPhase.BEGIN, frame=still, target_mask=mask[:10])
            call(client_s, track, bad, PushTrackReply, 30.0)
        with pytest.raises(RemoteError, match="unknown session_id 'push-9'"):
            call(
                client_s,
                track,
                PushTrackRequest(PushTrackPhase.END, "push-9"),
                PushTrackReply,
                30.0,
            )
        with pytest.raises(RemoteError, match="expected a PushTrackRequest"):
            call(client_s, track, Empty(), PushTrackReply, 30.0)
        ended = call(
            client_s,
            track,
            PushTrackRequest(PushTrackPhase.END, begun.session_id),
            PushTrackReply,
            30.0,
        )
        assert ended.ended and ended.descriptor is None  # a push that moved nothing teaches nothing


# ------------------------------------------------------------------------------ push tracking


def _pushes() -> list[RgbdFrame]:
    """A red box pushed twice beside two others (frames before, after 1, after 2; 240×180)."""
    from perception.push.synthetic import SyntheticBox, render

    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    blue = SyntheticBox((0.12, 0.05), (0.06, 0.06, 0.06), 0.5, (40, 60, 200), striped=True)
    green = SyntheticBox((-0.11, 0.07), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    b1 = red.moved(0.07, 0.03, 0.4)
    b2 = b1.moved(-0.05, 0.06, -0.3)
    return [render([b, blue, green], 240, 180) for b in (red, b1, b2)]


@pytest.mark.slow
def test_push_tracking_follows_one_object_across_pushes_and_keeps_its_descriptor() -> None:
    from perception.push.session import PushTrackingConfig

    svc = PerceptionService(push=PushTrackingConfig(pixel_stride=1))
    frames = _pushes()
    red = (frames[0].labels == 1).astype(np.uint8)  # type: ignore[union-attr]
    begun = svc.push_track(PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[0], target_mask=red))
    assert begun.phase is PushTrackPhase.BEGIN and begun.n_hypotheses > 0
    assert begun.mask.shape == frames[0].shape and len(begun.points_world) > 0
    assert not begun.verified and not begun.ended
    sid = begun.session_id
    first = svc.push_track(
        PushTrackRequest(PushTrackPhase.AFTER, sid, frames[1], None, np.array([0.07, 0.03, 0.0]))
    )
    assert first.changed and first.moved and first.verified and first.learned
    assert first.motion_m > 0.03 and first.n_verified > 0 and first.pushes == 1
    on_red = first.mask.astype(bool) & (frames[1].labels == 1)  # type: ignore[operator]
    assert on_red.sum() > 0.85 * (frames[1].labels == 1).sum()  # type: ignore[union-attr]
    last = svc.push_track(PushTrackRequest(PushTrackPhase.AFTER, sid, frames[2], end=True))
    assert last.verified and last.ended and last.pushes == 2
    assert last.n_verified >= first.n_verified
    assert last.descriptor is not None and last.descriptor.object_id == sid
    assert last.descriptor.n_points > 0 and last.descriptor.pushes == 2
    assert list(svc.learned_objects()) == [sid]
    with pytest.raises(InputError, match="unknown session_id"):
        svc.push_track(PushTrackRequest(PushTrackPhase.AFTER, sid, frames[2]))
    back = decode(encode(last), PushTrackReply)
    np.testing.assert_array_equal(back.mask, last.mask)
    assert back.descriptor == last.descriptor


def test_push_tracking_masks_come_back_on_the_frames_grid_when_subsampled() -> None:
    svc = PerceptionService()  # every second pixel, the default
    frames = _pushes()
    red = (frames[0].labels == 1).astype(np.uint8)  # type: ignore[union-attr]
    begun = svc.push_track(PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[0], target_mask=red))
    assert begun.mask.shape == frames[0].shape
    share = (begun.mask.astype(bool) & (red > 0)).sum() / max(1, int(begun.mask.sum()))
    assert share > 0.75


@pytest.mark.slow
def test_push_tracking_refuses_bad_requests_and_keeps_a_bounded_number_of_sessions() -> None:
    svc = PerceptionService(max_push_sessions=2)
    f = _pushes()[0]
    with pytest.raises(InputError, match="needs the frame before"):
        svc.push_track(PushTrackRequest(PushTrackPhase.BEGIN))
    with pytest.raises(InputError, match="starts a new session"):
        svc.push_track(PushTrackRequest(PushTrackPhase.BEGIN, "push-1", f))
    ids = [
        svc.push_track(PushTrackRequest(PushTrackPhase.BEGIN, frame=f)).session_id for _ in range(3)
    ]
    assert ids == ["push-1", "push-2", "push-3"]
    with pytest.raises(
        InputError, match=r"unknown session_id 'push-1'; open: \['push-2', 'push-3'\]"
    ):
        svc.push_track(PushTrackRequest(PushTrackPhase.AFTER, "push-1", f))
    with pytest.raises(InputError, match="needs the frame after"):
        svc.push_track(PushTrackRequest(PushTrackPhase.AFTER, "push-2"))
    ended = svc.push_track(PushTrackRequest(PushTrackPhase.END, "push-3"))
    assert ended.ended and ended.descriptor is None and ended.pushes == 0
    assert svc.learned_objects() == {}


@pytest.mark.slow
def test_segment_follows_a_verified_object_a_later_push_moved() -> None:
    from perception.push.session import PushTrackingConfig

    svc = PerceptionService(push=PushTrackingConfig(pixel_stride=1))
    frames = _pushes()
    red = (frames[0].labels == 1).astype(np.uint8)  # type: ignore[union-attr]
    sid = svc.push_track(
        PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[0], target_mask=red)
    ).session_id
    first = svc.push_track(
        PushTrackRequest(PushTrackPhase.AFTER, sid, frames[1], None, np.array([0.07, 0.03, 0.0]))
    )
    assert first.verified
    # the red box moves again without a push of its own (a neighbour's push bumped it)
    reply = svc.segment(SegmentRequest(frames[2], rank=False, follow_sessions=[sid, "push-99"]))
    assert reply.followed_sessions == [sid]
    assert svc.push_track(PushTrackRequest(PushTrackPhase.END, sid)).pushes == 1  # not a push
    assert reply.followed_masks is not None and reply.followed_masks.shape == (1, *frames[2].shape)
    found = reply.followed_masks[0].astype(bool)
    truth = frames[2].labels == 1  # type: ignore[operator]
    assert (found & truth).sum() > 0.8 * truth.sum() and (found & ~truth).sum() < 0.1 * truth.sum()
    held = np.bincount(reply.labels[found].astype(np.int64)).argmax()
    assert held > 0 and (reply.labels == held).sum() <= 1.2 * truth.sum()
    back = decode(encode(reply), SegmentationMsg)
    assert back.followed_sessions == [sid]
    # nothing to follow: the reply says so
    plain = svc.segment(SegmentRequest(frames[2], rank=False))
    assert plain.followed_sessions == [] and plain.followed_masks is None


def test_segment_request_bounds_the_sessions_to_follow() -> None:
    with pytest.raises(ValueError, match="follow_sessions"):
        SegmentRequest(_pushes()[0], follow_sessions=[f"push-{i}" for i in range(65)])


@pytest.mark.slow
def test_segment_joins_what_moved_with_a_known_object_whatever_its_colour() -> None:
    """A red box striped yellow is pushed; a segmentation holding the whole box comes back
    with only its red pixels known: the yellow stripes moved with the box under the
    session's push and join it; without the session they are another object (colour)."""
    from perception.cloud import frame_to_cloud
    from perception.push.session import PushTrackingConfig
    from perception.push.synthetic import SyntheticBox, render
    from perception.segment import SegmentConfig

    box = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40), striped=True)
    green = SyntheticBox((-0.12, 0.07), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    frames = [render([b, green], 240, 180) for b in (box, box.moved(0.07, 0.03, 0.4))]

    def by_truth(frame: RgbdFrame) -> Segmentation:
        cloud = frame_to_cloud(frame, SegmentConfig().cloud)
        assert cloud.gt_labels is not None
        return make_segmentation(cloud, cloud.gt_labels.astype(np.int32))

    svc = PerceptionService(segment=by_truth, push=PushTrackingConfig(pixel_stride=1))
    whole = frames[0].labels == 1  # type: ignore[operator]
    sid = svc.push_track(
        PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[0], target_mask=whole.astype(np.uint8))
    ).session_id
    after = svc.push_track(
        PushTrackRequest(PushTrackPhase.AFTER, sid, frames[1], None, np.array([0.07, 0.03, 0.0]))
    )
    assert after.verified and after.moved
    f = frames[1]
    on_box = f.labels == 1  # type: ignore[operator]
    red = on_box & (f.rgb[..., 0].astype(int) > 2 * f.rgb[..., 1].astype(int))
    assert 0.2 < red.sum() / on_box.sum() < 0.8  # two colours, each a good part of the box
    known = red[None].astype(np.uint8)
    joined = svc.segment(SegmentRequest(f, rank=False, known_masks=known, known_sessions=[sid]))
    held = np.unique(joined.labels[on_box & (joined.labels > 0)])
    assert len(held) == 1, held  # the box is one segment
    assert joined.n_segments == 2  # the box and the green one
    apart = svc.segment(SegmentRequest(f, rank=False, known_masks=known))
    assert len(np.unique(apart.labels[on_box & (apart.labels > 0)])) > 1
    with pytest.raises(ValueError, match="one per known mask"):
        SegmentRequest(f, known_masks=known, known_sessions=[sid, sid])


def halves(frame: RgbdFrame) -> tuple[np.ndarray, np.ndarray]:
    """The left and right halves (image columns) of ground-truth object 1's pixels."""
    on_box = frame.labels == 1  # type: ignore[operator]
    cols = np.flatnonzero(on_box.any(axis=0))
    left = on_box.copy()
    left[:, (cols[0] + cols[-1]) // 2 :] = False
    return left, on_box & ~left


def by_halves(frame: RgbdFrame) -> Segmentation:
    """The ground truth as a segmentation, object 1's right half as a segment of its own (3)."""
    from perception.cloud import frame_to_cloud
    from perception.segment import SegmentConfig

    cloud = frame_to_cloud(frame, SegmentConfig().cloud)
    assert cloud.gt_labels is not None
    labels = cloud.gt_labels.astype(np.int32)
    _, right = halves(frame)
    labels[right.ravel()[cloud.pixel_index]] = 3
    return make_segmentation(cloud, labels)


@pytest.mark.slow
def test_segment_joins_a_piece_that_moved_with_a_known_object_and_says_it_is_a_hypothesis() -> None:
    """A red box seen as two segments (its left and right halves) is pushed; only its left
    half is known: the right half's segment moved by the session's motion and joins it, the
    reply naming the session as a hypothesis (one push direction); after a second push at
    90° to the first it joins again, confirmed; the green box that stood still stays apart."""
    from perception.push.session import PushTrackingConfig
    from perception.push.synthetic import SyntheticBox, render

    box = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    green = SyntheticBox((-0.12, 0.07), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    b1 = box.moved(0.07, 0.0, 0.0)
    b2 = b1.moved(0.0, 0.07, 0.0)
    frames = [render([b, green], 240, 180) for b in (box, b1, b2)]

    svc = PerceptionService(segment=by_halves, push=PushTrackingConfig(pixel_stride=1))
    whole = frames[0].labels == 1  # type: ignore[operator]
    sid = svc.push_track(
        PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[0], target_mask=whole.astype(np.uint8))
    ).session_id
    for k, (f, shift) in enumerate(zip(frames[1:], ((0.07, 0.0), (0.0, 0.07)), strict=True)):
        after = svc.push_track(
            PushTrackRequest(PushTrackPhase.AFTER, sid, f, None, np.array([*shift, 0.0]))
        )
        assert after.verified and after.moved
        left, right = halves(f)
        known = left[None].astype(np.uint8)
        reply = svc.segment(SegmentRequest(f, rank=False, known_masks=known, known_sessions=[sid]))
        on_box = left | right
        assert len(np.unique(reply.labels[on_box & (reply.labels > 0)])) == 1  # one segment
        assert reply.n_segments == 2  # the box and the green one
        assert reply.joined_sessions == ([sid] if k == 0 else [])
    back = decode(encode(reply), SegmentationMsg)
    assert back.joined_sessions == []


@pytest.mark.slow
def test_segment_merges_two_verified_halves_that_moved_as_one_until_confirmed() -> None:
    """A red box seen as two segments, each half verified by a push of its own session: the
    second push moved the first half by the second's motion, so the reply makes them one
    segment, merged and not trusted (one push direction); a third push at 90° confirms it;
    the green box that stood still is never merged."""
    from perception.push.session import PushTrackingConfig
    from perception.push.synthetic import SyntheticBox, render

    box = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    green = SyntheticBox((-0.14, 0.09), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    shifts = ((0.07, 0.0), (0.0, 0.07), (-0.07, 0.0))
    boxes = [box]
    for dx, dy in shifts:
        boxes.append(boxes[-1].moved(dx, dy, 0.0))
    frames = [render([b, green], 240, 180) for b in boxes]

    svc = PerceptionService(segment=by_halves, push=PushTrackingConfig(pixel_stride=1))

    def push(sid: str, k: int) -> None:
        vec = np.array([*shifts[k], 0.0])
        reply = svc.push_track(
            PushTrackRequest(PushTrackPhase.AFTER, sid, frames[k + 1], None, vec)
        )
        assert reply.verified and reply.moved

    def begin(k: int, half: int) -> str:
        mask = halves(frames[k])[half].astype(np.uint8)
        return svc.push_track(
            PushTrackRequest(PushTrackPhase.BEGIN, frame=frames[k], target_mask=mask)
        ).session_id

    def segment(k: int, known: list[str], follow: list[str] = []) -> SegmentationMsg:  # noqa: B006
        right = halves(frames[k])[1][None].astype(np.uint8)
        return svc.segment(
            SegmentRequest(
                frames[k],
                rank=False,
                known_masks=right if known else None,
                known_sessions=known,
                follow_sessions=follow,
            )
        )

    a = begin(0, 0)
    push(a, 0)
    first = svc.segment(SegmentRequest(frames[1], rank=False, follow_sessions=[a]))
    assert first.followed_sessions == [a] and first.merged_sessions == {}
    b = begin(1, 1)
    push(b, 1)
    # b's push moved a (which the tree follows: it is not where it was) by b's motion
    on_box = frames[2].labels == 1  # type: ignore[operator]
    reply = segment(2, [b], [a])
    assert reply.followed_sessions == [a]
    assert reply.merged_sessions == {b: b, a: b}
    assert set(reply.joined_sessions) == {a, b}  # a hypothesis: not to be trusted
    assert len(np.unique(reply.labels[on_box & (reply.labels > 0)])) == 1
    assert reply.n_segments == 2  # the box and the green one
    push(b, 2)
    reply = segment(3, [b], [a])
    assert reply.merged_sessions == {b: b, a: b}
    assert reply.joined_sessions == []  # confirmed by a push at 90°
    back = decode(encode(reply), SegmentationMsg)
    assert back.merged_sessions == {b: b, a: b}


@pytest.mark.slow
def test_segment_extends_a_known_object_over_what_a_push_uncovered() -> None:
    """A red box whose right end a tall box in front hid when its session last saw it; the tall
    box is pushed away: the newly seen end, a segment of its own, joins the known object; the
    same request without the session (nothing known of what it saw) leaves it apart."""
    from perception.cloud import frame_to_cloud
    from perception.push.session import PushTrackingConfig
    from perception.push.synthetic import SyntheticBox, render
    from perception.segment import SegmentConfig

    red = SyntheticBox((0.0, 0.0), (0.14, 0.06, 0.04), 0.0, (200, 40, 40))
    tall = SyntheticBox((0.06, -0.08), (0.04, 0.03, 0.16), 0.0, (40, 60, 200))
    before = render([red, tall], 240, 180)
    after = render([red, tall.moved(0.16, 0.0, 0.0)], 240, 180)
    seen_then = before.labels == 1  # type: ignore[operator]
    on_red = after.labels == 1  # type: ignore[operator]
    new = on_red & ~seen_then
    assert new.sum() > 0.15 * on_red.sum()  # a good part of the box was hidden

    def by_truth_with_new_end(frame: RgbdFrame) -> Segmentation:
        cloud = frame_to_cloud(frame, SegmentConfig().cloud)
        assert cloud.gt_labels is not None
        labels = cloud.gt_labels.astype(np.int32)
        labels[new.ravel()[cloud.pixel_index]] = 3
        return make_segmentation(cloud, labels)

    svc = PerceptionService(segment=by_truth_with_new_end, push=PushTrackingConfig(pixel_stride=1))
    sid = svc.push_track(
        PushTrackRequest(PushTrackPhase.BEGIN, frame=before, target_mask=seen_then.astype(np.uint8))
    ).session_id
    known = (on_red & seen_then)[None].astype(np.uint8)
    reply = svc.segment(SegmentRequest(after, rank=False, known_masks=known, known_sessions=[sid]))
    assert len(np.unique(reply.labels[on_red & (reply.labels > 0)])) == 1
    assert reply.n_segments == 2  # the red box and the tall one
    assert reply.extended_sessions == [sid]
    apart = svc.segment(SegmentRequest(after, rank=False, known_masks=known))
    assert len(np.unique(apart.labels[on_red & (apart.labels > 0)])) == 2
