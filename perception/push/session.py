"""One pushed object followed across its pushes: the push pipeline the tree and ``eval push`` run.

A :class:`PushSession` starts on the frame before the first push, with the mask of the segment
that is to be pushed (Schiebener et al., §III–IV): a :class:`~perception.push.tracker.PushTracker`
generates hypotheses and the one standing for the segment is the object. After each push the
frame after it is analysed by the same tracker, so the object's points accumulate, are
verified and extended push after push, and a descriptor of the object is learned from the
segmentations after the first pushes the hand made (§V-D)::

    session = PushSession(before, target_mask, config)
    points = session.target_points            # what to push: the followed object
    step = session.after_push(after, push_vector_world, pushed=True)
    step.mask, step.verified, step.moved      # ... push again, then
    model = session.model                     # the learned descriptor (None: none)

The perception service keeps one per pushed object (``perception/push_track``), and
``interseg eval push`` drives the same class. Each step also names the neighbours the push
flung or turned over (:func:`disturbed`), which the service's reply says.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.comoving import MotionEvidence
from perception.push.cloud import OrganisedCloud, organise
from perception.push.descriptor import DescriptorConfig, ObjectModel, learn_after_push
from perception.push.tracker import PushTracker, TrackerConfig, pushed_hypothesis
from perception.push.tracking.relocalisation import AfterView
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis


@dataclass(frozen=True)
class PushTrackingConfig:
    """How pushed objects are tracked, verified and learned.

    Attributes:
        tracker: hypotheses, change detection, relocalisation, verification and extension.
        descriptor: the descriptor learned of a pushed object, and its recognition.
        pixel_stride: frames are analysed at every n-th pixel in x and y (1: every pixel);
            2 as in the paper, and the tracker's pixel-count parameters are set for it.
        learn: learn a descriptor of each pushed object.
        learn_pushes: the descriptor is learned after each of the first this many pushes
            the hand made; 2 because the paper learns from the segmentation after the
            second push.
    """

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    descriptor: DescriptorConfig = field(default_factory=DescriptorConfig)
    pixel_stride: int = 2
    learn: bool = True
    learn_pushes: int = 2

    def __post_init__(self) -> None:
        if self.pixel_stride < 1:
            raise InputError(f"pixel_stride must be at least 1, got {self.pixel_stride}")
        if self.learn_pushes < 1:
            raise InputError(f"learn_pushes must be at least 1, got {self.learn_pushes}")


def subsample(frame: RgbdFrame, stride: int) -> RgbdFrame:
    """Every ``stride``-th pixel of ``frame`` in x and y (from pixel 0), intrinsics adjusted so
    that every kept pixel back-projects to the same point; ``stride`` 1 returns ``frame``."""
    if stride == 1:
        return frame
    if stride < 1:
        raise InputError(f"stride must be at least 1, got {stride}")
    K = frame.K.copy()
    K[0, 0] /= stride
    K[1, 1] /= stride
    K[0, 2] /= stride
    K[1, 2] /= stride
    s = slice(None, None, stride)
    return RgbdFrame(
        rgb=np.ascontiguousarray(frame.rgb[s, s]),
        depth=np.ascontiguousarray(frame.depth[s, s]),
        K=K,
        T_world_cam=frame.T_world_cam,
        stamp_s=frame.stamp_s,
        labels=None if frame.labels is None else np.ascontiguousarray(frame.labels[s, s]),
        frame_id=frame.frame_id,
    )


def subsample_mask(mask: np.ndarray, stride: int) -> np.ndarray:
    """A (H, W) mask on the grid :func:`subsample` keeps."""
    return mask if stride == 1 else np.ascontiguousarray(mask[::stride, ::stride])


def upsample_mask(mask: np.ndarray, stride: int, shape: tuple[int, int]) -> np.ndarray:
    """A mask of the :func:`subsample` grid on the full (H, W) ``shape``: each full pixel takes
    the value of the kept pixel it was subsampled to."""
    if stride == 1:
        return mask
    full = np.repeat(np.repeat(mask, stride, axis=0), stride, axis=1)
    return np.ascontiguousarray(full[: shape[0], : shape[1]])


@dataclass(frozen=True)
class Disturbed:
    """A neighbour a push moved much more than it pushed, or turned over (see
    :func:`disturbed`).

    Attributes:
        hypothesis_id: the neighbour's hypothesis (the first, when several moved as one).
        motion_m: mean displacement of its points, metres.
        push_m: how far the push was to move the pushed object, metres (0: unknown).
        tilt_deg: how far its up axis tilted, degrees.
        turn_deg: how far it turned in all, degrees.
        how: ``flung``, ``toppled`` or ``turned`` (the first that holds, in that order: a
            toppled object also turned).
    """

    hypothesis_id: int
    motion_m: float
    push_m: float
    tilt_deg: float
    turn_deg: float
    how: str


@dataclass(frozen=True)
class DisturbanceConfig:
    """When a neighbour's motion under a push is said (:func:`disturbed`).

    Attributes:
        far_factor: it moved more than this many times the push: flung (a neighbour pushed
            along moves no farther than the push; 2 leaves room for the slide after it).
        tilt_deg: its up axis tilted more than this: toppled (30°: a box on a face that
            tilted so has fallen or leans on something).
        turn_deg: it turned more than this about any axis: turned (45°: a neighbour pushed
            along turns a little, not by an eighth of a turn).
        same_motion_m: accepted hypotheses whose motions move the points within this of each
            other are one object (the followed one, or one neighbour); metres.
    """

    far_factor: float = 2.0
    tilt_deg: float = 30.0
    turn_deg: float = 45.0
    same_motion_m: float = 0.02


def _angles_deg(T: np.ndarray) -> tuple[float, float]:
    """(tilt of the up axis, whole turn) of a (4, 4) rigid motion, degrees."""
    R = np.asarray(T, np.float64)[:3, :3]
    tilt = float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
    turn = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    return tilt, turn


def _same_motion(a: HypothesisOutcome, b: HypothesisOutcome, tol_m: float) -> bool:
    """Whether two outcomes move ``a``'s points alike (mean distance within ``tol_m``)."""
    src = a.before.points_world if a.before is not None and len(a.before) else None
    if src is None:
        return bool(np.linalg.norm(a.T_motion[:3, 3] - b.T_motion[:3, 3]) <= tol_m)
    pts = np.asarray(src, np.float64)
    pa = pts @ a.T_motion[:3, :3].T + a.T_motion[:3, 3]
    pb = pts @ b.T_motion[:3, :3].T + b.T_motion[:3, 3]
    return float(np.mean(np.linalg.norm(pa - pb, axis=1))) <= tol_m


def disturbed(
    analysis: PushAnalysis,
    push_vector_world: np.ndarray | None,
    config: DisturbanceConfig | None = None,
) -> list[Disturbed]:
    """The neighbours a push flung or turned over: accepted motions of other objects than the
    followed one (accepted hypotheses whose motion is not the followed object's), one per
    distinct motion, that moved more than ``far_factor`` times the push
    (``push_vector_world``, (3,) metres; unknown: the followed object's motion), or tilted or
    turned more than :class:`DisturbanceConfig` allows. A neighbour whose motion was not
    accepted (not relocalised) is not seen here."""
    cfg = config or DisturbanceConfig()
    followed = tracked_outcome(analysis)
    push_m = 0.0 if push_vector_world is None else float(np.linalg.norm(push_vector_world))
    if push_m <= 0.0 and followed is not None:
        push_m = float(followed.motion_m)
    seen: list[HypothesisOutcome] = [] if followed is None else [followed]
    out: list[Disturbed] = []
    for o in sorted(analysis.accepted, key=lambda o: -o.motion_m):
        if any(_same_motion(o, s, cfg.same_motion_m) for s in seen):
            continue
        seen.append(o)
        tilt, turn = _angles_deg(o.T_motion)
        how = (
            "flung"
            if push_m > 0.0 and o.motion_m > cfg.far_factor * push_m
            else "toppled"
            if tilt > cfg.tilt_deg
            else "turned"
            if turn > cfg.turn_deg
            else ""
        )
        if how:
            out.append(Disturbed(o.hypothesis_id, float(o.motion_m), push_m, tilt, turn, how))
    return out


def disturbed_words(found: list[Disturbed]) -> str:
    """``; the push flung a neighbour: it moved 0.21 m, 4.2× the push's 0.05 m (tilted 3°)``,
    one clause per neighbour; "" when none."""
    out = []
    for d in found:
        far = (
            f"moved {d.motion_m:.2f} m, {d.motion_m / d.push_m:.1f}× the push's {d.push_m:.2f} m"
            if d.push_m > 0.0
            else f"moved {d.motion_m:.2f} m"
        )
        out.append(
            f"; the push {d.how} a neighbour: it {far}, tilted {d.tilt_deg:.0f}°, "
            f"turned {d.turn_deg:.0f}°"
        )
    return "".join(out)


@dataclass
class PushStep:
    """What one push did to the session's object.

    Attributes:
        analysis: the tracker's analysis of the push.
        mask: (H, W) bool, the object's pixels in the frame after the push (all False when
            the object was lost).
        moved: the push moved the object and its motion was accepted (verified now).
        verified: the object is verified: a push of the session accepted its motion, and it
            is followed (with ``mask`` and ``points_world``).
        motion_m: mean displacement of the object's points under the accepted motion, metres
            (0 when it was not accepted).
        n_verified: the object's points verified by at least one push.
        points_world: (N, 3) float64 the object's points after the push, world frame (empty
            when it was lost).
        learned: a descriptor was learned (or improved) from this push.
        disturbed: the neighbours the push flung or turned over (:func:`disturbed`).
    """

    analysis: PushAnalysis
    mask: np.ndarray
    moved: bool
    verified: bool
    motion_m: float
    n_verified: int
    points_world: np.ndarray
    learned: bool = False
    disturbed: list[Disturbed] = field(default_factory=list)


class PushSession:
    """One pushed object followed across its pushes (see the module docstring).

    Args:
        before: the frame before the first push (already subsampled, see
            :attr:`PushTrackingConfig.pixel_stride`).
        target_mask: (H, W) or (H*W,) bool of ``before``, the segment that is pushed; the
            hypothesis standing for it (:func:`~perception.push.tracker.pushed_hypothesis`)
            is the object. None: the object is the one the first push verifies with most
            points (as in the paper).
        config: parameters.

    Raises:
        InputError: a frame without valid depth, or a mask that does not fit ``before``.
    """

    def __init__(
        self,
        before: RgbdFrame,
        target_mask: np.ndarray | None = None,
        config: PushTrackingConfig | None = None,
    ) -> None:
        self.config = config or PushTrackingConfig()
        self.shape = before.shape
        self.tracker = PushTracker(self.config.tracker)
        self.hypotheses = self.tracker.observe_before(before)
        self.target: Hypothesis | None = None
        if target_mask is not None:
            mask = np.asarray(target_mask)
            h, w = self.shape
            if mask.shape not in ((h, w), (h * w,)):
                raise InputError(
                    f"target mask {mask.shape} does not fit the frame before the push {self.shape}"
                )
            tid = pushed_hypothesis(self.hypotheses, mask.astype(bool).reshape(-1))
            self.target = next((hy for hy in self.hypotheses if hy.id == tid), None)
        #: the descriptor learned so far (None: none yet)
        self.model: ObjectModel | None = None
        #: pushes analysed, and of them the pushes the hand made
        self.pushes = 0
        self.pushes_made = 0
        self.last: PushStep | None = None
        #: the object's last accepted motion and the scene before it (None: none yet)
        self.motion: MotionEvidence | None = None

    @property
    def plane(self) -> np.ndarray | None:
        """(4,) supporting plane of the latest frame, world frame."""
        return self.tracker.plane

    @property
    def target_points(self) -> np.ndarray | None:
        """(N, 3) float64 what to push next: the followed object, else the hypothesis
        standing for the pushed segment (None: neither)."""
        if self.tracker.tracked:
            return self.tracker.tracked[0].points_world
        return None if self.target is None else self.target.points_world

    @property
    def target_mask(self) -> np.ndarray:
        """(H, W) bool, the object's pixels in the latest frame (all False: none known)."""
        if self.last is not None:
            return self.last.mask
        if self.target is None:
            return np.zeros(self.shape, bool)
        return self.target.mask(self.shape)

    @property
    def verified(self) -> bool:
        """A push of the session accepted the object's motion and it is followed."""
        tracked = self.tracker.tracked
        return bool(tracked) and tracked[0].n_confirmed > 0

    def after_push(
        self,
        after: RgbdFrame,
        push_vector_world: np.ndarray | None = None,
        pushed: bool = True,
        counted: bool = True,
        view: AfterView | None = None,
    ) -> PushStep:
        """Analyse the frame after a push of the object.

        Args:
            after: the frame after the push (subsampled as the one before).
            push_vector_world: (3,) the push's intended displacement of the object, metres,
                world frame (None or zeros: unknown); the object is also looked for there.
            pushed: whether the hand made the push; a push refused or stopped on its way
                teaches the descriptor nothing.
            counted: whether it counts as one of the object's pushes (False: a look after
                another object's push, to follow this one where that push moved it).
            view: ``after`` organised with its colour tree, when already built (see
                :meth:`~perception.push.tracker.PushTracker.observe_after`).

        Raises:
            InputError: a frame of another size than the one before, without valid depth,
                or a push vector that is not 3 finite numbers.
        """
        if after.shape != self.shape:
            raise InputError(
                f"the frame after the push {after.shape} is not the size of the one before "
                f"{self.shape}"
            )
        first = None if self.tracker.tracked or self.target is None else self.target.id
        before, plane = self.tracker.state.before, self.tracker.plane
        a = self.tracker.observe_after(after, first, push_vector=push_vector_world, view=view)
        self.pushes += 1 if counted else 0
        learned = False
        if pushed:
            self.pushes_made += 1
            if self.config.learn and self.pushes_made <= self.config.learn_pushes:
                model = learn_after_push(self.model, organise(after), a, self.config.descriptor)
                learned = model is not self.model
                self.model = model
        tracked = self.tracker.tracked
        outcome = tracked_outcome(a)
        if outcome is not None and before is not None and plane is not None:
            self.motion = motion_evidence(before, plane, outcome.T_motion, self.config.tracker)
        mask = (
            np.zeros(self.shape, bool)
            if a.segment_mask is None
            else np.asarray(a.segment_mask, bool).reshape(self.shape)
        )
        step = PushStep(
            analysis=a,
            mask=mask,
            moved=bool(a.objects),
            verified=self.verified,
            motion_m=0.0 if outcome is None else float(outcome.motion_m),
            n_verified=tracked[0].n_confirmed if tracked else 0,
            points_world=(tracked[0].points_world if tracked else np.zeros((0, 3))),
            learned=learned,
            disturbed=disturbed(a, push_vector_world) if pushed else [],
        )
        self.last = step
        return step


def tracked_outcome(analysis: PushAnalysis) -> HypothesisOutcome | None:
    """The accepted outcome of the object a push's analysis follows (None: none moved)."""
    if not analysis.objects:
        return None
    tid = analysis.objects[0].id
    return next((o for o in analysis.outcomes if o.accepted and o.hypothesis_id == tid), None)


def motion_evidence(
    before: OrganisedCloud, plane: np.ndarray, T_motion: np.ndarray, config: TrackerConfig
) -> MotionEvidence:
    """The evidence of an accepted motion: the points of ``before`` above its table
    (``plane``, (4,) world frame; the verification's minimum height) and the motion, matched
    with the tracker's verification distance and colour weight."""
    up = np.asarray(plane[:3], np.float64)
    height = np.nan_to_num(before.points_world @ up + float(plane[3]), nan=-1.0)
    keep = before.valid & (height > config.verify.min_height_m)
    return MotionEvidence(
        np.asarray(before.points_world[keep], np.float64),
        np.asarray(before.chroma[keep], np.float64),
        np.asarray(T_motion, np.float64),
        distance_m=config.verify.point_distance_m,
        colour_weight_m=config.icp.colour_weight_m,
    )
