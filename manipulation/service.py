"""The manipulation node's services on the bus: ``manipulation/push`` and ``manipulation/choose``.

``manipulation/choose`` (ChoosePushRequest → ChoosePushReply) ranks object hypotheses with
:func:`manipulation.choice.choose_push`, the reachability coming from the arms' IK.

A push request is planned with :func:`manipulation.planner.plan_push` for the arms the driver
node reports (their base poses come from the configuration or, when not configured, from each
arm's reported ``arm/state``: ``T_world_base = T_world_ee · FK(q)⁻¹``) — around the other
objects when the request carries the scene's points (an obstacle map of them, the target's box
left out) — then executed with :func:`manipulation.executor.execute_plan` through the
driver's ``arm/move`` and ``arm/home``; the latest ``ft/wrench`` publication is reported with
a contact. Refused and contact-stopped pushes are tried again by the push retry policy
(:func:`manipulation.retry.push_with_retries`, the one ``interseg eval push`` uses too):
towards the next central point after a refusal, from another side after a contact; the
outcome is the last attempt's.
A push ended by ``arm/stop`` comes back ``STOPPED`` and is never planned again; only a stop
does (an operator's, the tree's): a move that gets no reply within ``move_timeout_s`` is
stopped by this node, which releases its own stop once the driver answered it, and the push
ends ``FAILED`` (after the hand's recovery). A push whose
next request to the arm cannot be sent because this node is shutting down (its session
closed, e.g. after Ctrl-C) ends at once without an outcome (an error reply, if any can still
leave): nothing is tried again. This node releases (``arm/resume``) only a stop it sent
itself, and only if no stop came after it: a stop from anyone else holds until whoever
stopped the arm releases it (the tree does when a run begins); one of its own that the driver
did not answer is released by the next push request.
A malformed request gets an error reply and the service keeps serving.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bus.errors import InputError, IntersegError, RequestTimeout
from bus.keys import Node
from bus.manipulation_msgs import (
    ChoosePushReply,
    ChoosePushRequest,
    PushCandidate,
    PushOutcome,
    PushRequest,
    PushStatus,
)
from bus.messages import (
    Ack,
    ArmRequest,
    ArmState,
    CartesianMove,
    MoveOutcome,
    Wrench,
)
from bus.node import NodeHandle
from bus.rpc import Client, Server
from manipulation.choice import ChoiceConfig, Hypothesis, choose_push
from manipulation.clearance import ObstacleMap
from manipulation.executor import ExecReport, ExecStatus, MovesUnavailable, execute_plan
from manipulation.kinematics import ArmModel, PandaKinematics
from manipulation.planner import (
    CameraModel,
    PushConfig,
    PushPlan,
    PushTarget,
    Workspace,
    obstacle_map,
    reachability_check,
)
from manipulation.retry import PushAsk, RetryConfig, push_with_retries, standing_target

#: how long after its call a stop this node sent may still reach the driver, seconds
OWN_STOP_TRANSIT_S = 0.5
logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ManipulationServiceConfig:
    """Configuration of the manipulation node.

    Attributes:
        arm_ids: the arms that may push (each served by the driver node's ``arm/*`` keys).
        base_poses: optional ``arm_id → (4, 4) T_world_base``; arms not listed get their base
            pose from their reported state.
        tool_offset_m: TCP beyond the flange (must match the driver's ``T_world_ee``).
        push: planner settings (force limits, speeds); a request's ``push_distance_m``
            overrides its distance, its ``central_point_world`` (or this one) is tried first.
        move_timeout_s: how long one stage may take.
        state_timeout_s: how long ``arm/state`` may take.
        wrench_max_age_s: an ``ft/wrench`` older than this is not reported.
        retry: how a refused or contact-stopped push is tried again.
    """

    arm_ids: tuple[str, ...] = ("arm0",)
    base_poses: Mapping[str, np.ndarray] = field(default_factory=dict)
    tool_offset_m: float = 0.105
    push: PushConfig = field(default_factory=PushConfig)
    move_timeout_s: float = 30.0
    state_timeout_s: float = 3.0
    wrench_max_age_s: float = 1.0
    retry: RetryConfig = field(default_factory=RetryConfig)


class _LatestWrench:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._wrench: Wrench | None = None
        self._at = 0.0

    def update(self, wrench: Wrench) -> None:
        with self._lock:
            self._wrench = wrench
            self._at = time.monotonic()

    def get(self, max_age_s: float) -> Wrench | None:
        with self._lock:
            if self._wrench is None or time.monotonic() - self._at > max_age_s:
                return None
            return self._wrench


def _request_to_problem(
    req: PushRequest, cfg: ManipulationServiceConfig
) -> tuple[PushTarget, Workspace, CameraModel | None, PushConfig, ObstacleMap | None, PushAsk]:
    """Turn a request into planner inputs; raises InputError on inconsistent values."""
    try:
        workspace = Workspace(req.workspace_min_world, req.workspace_max_world)
        if req.target_points_world is not None:
            target = standing_target(req.target_points_world, workspace.table_z_m)
        else:
            assert req.target_centroid_world is not None and req.target_extent_m is not None
            target = PushTarget.from_centroid(req.target_centroid_world, req.target_extent_m)
        camera = None
        if req.K is not None and req.T_world_cam is not None:
            camera = CameraModel(req.K, req.T_world_cam, req.image_width, req.image_height)
        push_cfg = dataclasses.replace(cfg.push, push_distance_m=float(req.push_distance_m))
        avoid = () if req.avoid_directions_world is None else req.avoid_directions_world
        turn = () if req.turn_from_world is None else req.turn_from_world
        ask = PushAsk(
            push_index=int(req.push_index),
            keep_pushable=bool(req.keep_pushable),
            repeat=bool(req.repeat),
            avoid_directions_world=tuple((float(x), float(y)) for x, y in avoid),
            turn_from_world=tuple((float(x), float(y)) for x, y in turn),
            central_point_world=(
                req.central_point_world
                if req.central_point_world is not None
                else cfg.push.central_point_world
            ),
        )
        obstacles = None
        if req.scene_points_world is not None:
            scene = req.scene_points_world
            # checked again here: a request built in-process skips the codec's checks
            if not isinstance(scene, np.ndarray) or scene.ndim != 2 or scene.shape[1] != 3:
                shape = getattr(scene, "shape", type(scene).__name__)
                raise InputError(f"scene_points_world must be (M, 3), got {shape}")
            obstacles = obstacle_map(scene.astype(np.float64), workspace, target)
    except InputError as exc:
        raise InputError(f"manipulation/push: {exc}") from exc
    return target, workspace, camera, push_cfg, obstacles, ask


class PushService:
    """The push handler with its bus clients (usable without zenoh through fakes in tests)."""

    def __init__(
        self,
        cfg: ManipulationServiceConfig,
        move: Client[MoveOutcome],
        state: Client[ArmState],
        home: Client[MoveOutcome],
        stop: Client[Any] | None = None,
        resume: Client[Any] | None = None,
    ) -> None:
        self.cfg = cfg
        self._move = move
        self._state = state
        self._home = home
        self._stop = stop
        self._resume = resume
        self.wrench = _LatestWrench()
        self._busy = threading.Lock()
        #: arm_id → wall-clock time just after this node stopped it itself (a move timeout)
        self._own_stops: dict[str, float] = {}
        self._kinematics = PandaKinematics(tool_offset_m=cfg.tool_offset_m)

    def _arms(self, arm_ids: list[str]) -> tuple[list[ArmModel], list[str]]:
        arms: list[ArmModel] = []
        problems: list[str] = []
        for arm_id in arm_ids or list(self.cfg.arm_ids):
            try:
                st = self._state.call(ArmRequest(arm_id), self.cfg.state_timeout_s)
                if arm_id in self.cfg.base_poses:
                    arms.append(
                        ArmModel(
                            arm_id,
                            np.asarray(self.cfg.base_poses[arm_id], dtype=np.float64),
                            self._kinematics,
                            q_seed=st.q[:7].copy() if len(st.q) >= 7 else None,
                        )
                    )
                else:
                    arms.append(
                        ArmModel.from_state(arm_id, st.q[:7], st.T_world_ee, self._kinematics)
                    )
            except IntersegError as exc:
                if self._closing():
                    raise MovesUnavailable(
                        "arm/state not asked: the manipulation node is shutting down"
                    ) from exc
                problems.append(f"{arm_id}: {exc}")
        return arms, problems

    def _closing(self) -> bool:
        """Whether this node's session is closed (the node is shutting down, e.g. its
        process was interrupted): nothing more can be sent to the arm."""
        try:
            return bool(self._move.session.is_closed())
        except Exception:  # a client without a zenoh session (tests' fakes)
            return False

    def _unavailable(self, what: str, exc: IntersegError) -> IntersegError:
        """The error to raise for ``what`` that failed with ``exc``: :class:`MovesUnavailable`
        (the push ends at once, without an outcome) when this node is shutting down."""
        if self._closing():
            return MovesUnavailable(f"{what} not sent: the manipulation node is shutting down")
        return exc

    def _send_move(self, move: CartesianMove) -> MoveOutcome:
        try:
            return self._move.call(move, self.cfg.move_timeout_s)
        except RequestTimeout:
            if self._stop is not None:
                self._stop_after_timeout(move.arm_id)
            raise
        except IntersegError as exc:
            raise self._unavailable("arm/move", exc) from exc

    def _stop_after_timeout(self, arm_id: str) -> None:
        """Stop the arm whose move got no reply in time. An answered stop has landed: it is
        released at once (unless a stop came after it), so that the push's recovery, and the
        tree after it, can move the arm — a move it then refuses as stopped was stopped by
        someone else. An unanswered one is released by the next push request."""
        assert self._stop is not None
        try:
            self._stop.call(ArmRequest(arm_id), self.cfg.state_timeout_s)
        except IntersegError:
            logger.exception("arm/stop after a move timeout failed")
            # the stop lands by then if ever (its re-sends end at its timeout), give or
            # take its transit
            self._own_stops[arm_id] = time.time() + OWN_STOP_TRANSIT_S
            return
        self._own_stops[arm_id] = time.time()
        self._release_own_stops([arm_id])

    def _send_home(self, arm_id: str) -> MoveOutcome:
        try:
            return self._home.call(ArmRequest(arm_id), self.cfg.move_timeout_s)
        except IntersegError as exc:
            raise self._unavailable("arm/home", exc) from exc

    def _release_own_stops(self, arm_ids: list[str]) -> None:
        """Release the stops this node sent itself, unless a stop came after them."""
        if self._resume is None:
            return
        for arm_id in arm_ids:
            own = self._own_stops.pop(arm_id, None)
            if own is None:
                continue
            try:
                self._resume.call(ArmRequest(arm_id, own), self.cfg.state_timeout_s)
            except IntersegError as exc:  # a driver without arm/resume has no latch
                logger.debug("arm/resume %s: %s", arm_id, exc)

    def choose(self, req: ChoosePushRequest) -> ChoosePushReply:
        """Rank hypotheses for pushing; see :func:`manipulation.choice.choose_push`."""
        try:
            workspace = Workspace(req.workspace_min_world, req.workspace_max_world)
            hyps = [
                Hypothesis(h.points_world, h.colors, h.relative_height, h.hypothesis_id)
                for h in req.hypotheses
            ]
        except InputError as exc:
            raise InputError(f"manipulation/choose: {exc}") from exc
        arms, problems = self._arms(req.arm_ids)
        if not arms:
            raise InputError(
                "manipulation/choose: no arm answered arm/state: " + "; ".join(problems)
            )
        cfg = ChoiceConfig(
            good_location_world=(
                workspace.centre_world
                if req.good_location_world is None
                else np.asarray(req.good_location_world, dtype=np.float64)
            ),
            table_z_m=workspace.table_z_m,
            min_extent_m=float(req.min_extent_m),
            table_min_xy=workspace.min_world[:2].copy(),
            table_max_xy=workspace.max_world[:2].copy(),
        )
        ranked = choose_push(hyps, cfg, reachability_check(arms), req.scene_points_world)
        return ChoosePushReply(
            [
                PushCandidate(
                    c.hypothesis_id,
                    c.accepted,
                    list(c.reasons),
                    float(c.distance_m),
                    np.asarray(c.centroid_world, dtype=np.float64),
                    np.asarray(c.extent_m, dtype=np.float64),
                    float(c.relative_height),
                )
                for c in ranked
            ]
        )

    def handle(self, req: PushRequest) -> PushOutcome:
        """Plan and execute one push; see the module docstring."""
        target, workspace, camera, push_cfg, obstacles, ask = _request_to_problem(req, self.cfg)
        if not self._busy.acquire(blocking=False):
            return PushOutcome(PushStatus.FAILED, reason="another push is in progress")
        try:
            # A stop from anyone else holds: the push's moves come back STOPPED. This node's
            # own stop (after a move timeout) is released, unless another came after it.
            self._release_own_stops(req.arm_ids or list(self.cfg.arm_ids))
            return self._handle(req, target, workspace, camera, push_cfg, obstacles, ask)
        finally:
            self._busy.release()

    def _handle(
        self,
        req: PushRequest,
        target: PushTarget,
        workspace: Workspace,
        camera: CameraModel | None,
        push_cfg: PushConfig,
        obstacles: ObstacleMap | None,
        ask: PushAsk,
    ) -> PushOutcome:
        problems: list[str] = []

        def arms() -> list[ArmModel]:
            found, why = self._arms(req.arm_ids)
            problems[:] = why
            return found

        def execute(plan: PushPlan) -> ExecReport:
            def home(arm_id: str = plan.arm_id) -> MoveOutcome:
                return self._send_home(arm_id)

            return execute_plan(
                plan,
                workspace,
                self._send_move,
                home,
                lambda: self.wrench.get(self.cfg.wrench_max_age_s),
            )

        res = push_with_retries(
            target, workspace, camera, obstacles, push_cfg, ask, self.cfg.retry, arms, execute
        )
        reason = res.reason
        if problems and res.report is None and res.status is ExecStatus.UNREACHABLE:
            return PushOutcome(
                PushStatus.FAILED,
                reason="; ".join([reason, "no arm answered arm/state: " + "; ".join(problems)]),
            )
        plan, report = res.plan, res.report
        if res.status is ExecStatus.PUSHED and plan is not None:
            logger.info(
                "pushed with %s by %s", plan.arm_id, plan.push_vector_world.round(3).tolist()
            )
        return PushOutcome(
            PushStatus(res.status.value),
            reason=reason,
            push_vector_world=(
                np.zeros(3) if plan is None else np.asarray(plan.push_vector_world, np.float64)
            ),
            predicted_end_world=(
                np.zeros(3) if plan is None else np.asarray(plan.predicted_end_world, np.float64)
            ),
            arm_id="" if plan is None else plan.arm_id,
            stage="" if report is None or report.stage is None else report.stage.value,
            wrench=None if report is None else report.wrench,
            planning_s=res.planning_s,
            planned_directions_world=np.array(res.planned_directions, np.float64).reshape(-1, 2),
            tried_directions_world=np.array(res.tried_directions, np.float64).reshape(-1, 2),
            beyond_reach=res.beyond_reach,
            tries=res.tries,
        )


def run_manipulation_service(
    node_handle: NodeHandle, cfg: ManipulationServiceConfig | None = None
) -> list[Server]:
    """Serve ``manipulation/push`` and ``manipulation/choose`` on ``node_handle`` (a
    :class:`~bus.node.NodeHandle` of the manipulation node) and subscribe to ``ft/wrench``.

    Returns:
        The servers (their lifetime is the node handle's).
    """
    cfg = cfg or ManipulationServiceConfig()
    service = PushService(
        cfg,
        node_handle.client(Node.ARM, "move", MoveOutcome),
        node_handle.client(Node.ARM, "state", ArmState),
        node_handle.client(Node.ARM, "home", MoveOutcome),
        node_handle.client(Node.ARM, "stop", Ack),
        node_handle.client(Node.ARM, "resume", Ack),
    )
    node_handle.subscribe(Node.FT, "wrench", Wrench, service.wrench.update)
    servers = [
        node_handle.serve("push", service.handle, PushRequest),
        node_handle.serve("choose", service.choose, ChoosePushRequest),
    ]
    logger.info("manipulation/push and /choose serving for arms %s", list(cfg.arm_ids))
    return servers
