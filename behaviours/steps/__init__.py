"""What each leaf of the tree does: the service calls (:class:`~behaviours.leaves.Call`) and the
pure steps between them (choose a target, verify a push, take stock).

This is the one package that knows the services' message contracts; :mod:`behaviours.trees`
only arranges these steps. By the step of the loop:

- :mod:`~behaviours.steps.state`: the scene and the pushed objects kept on the board, typed reads
  of the board.
- :mod:`~behaviours.steps.look`: capture, segment (or recognise verified objects), rank.
- :mod:`~behaviours.steps.decide`: start the run, pick the target, whether to ask or to push.
- :mod:`~behaviours.steps.dialog`: start the dialog, ask, take the answer.
- :mod:`~behaviours.steps.push`: the push, tracking what moved, stopping the arm.
- :mod:`~behaviours.steps.verify`: trust the segment of the verified object, split one that holds
  more.
- :mod:`~behaviours.steps.finish`: give up on a target, take stock, send the arm home.
"""

from behaviours.steps.decide import (
    answered,
    can_ask,
    can_push,
    has_question,
    pick_target,
    push_budget,
    questions_left,
    start_run,
)
from behaviours.steps.dialog import answer_call, ask_call, start_dialog_call
from behaviours.steps.finish import check_done, done, give_up, home_call, take_stock
from behaviours.steps.look import (
    STILL_THERE_M,
    STILL_THERE_SHARE,
    capture_call,
    distinct_objects,
    known_objects,
    lost_objects,
    rank_call,
    segment_call,
    still_there,
)
from behaviours.steps.push import (
    PUSHED_STAGES,
    begin_track_call,
    free_destination,
    moved_something,
    push_call,
    push_points,
    pushes_made,
    pushes_moved,
    pushes_tally,
    scene_points,
    stop_call,
    track_call,
    track_target,
    turn_from,
)
from behaviours.steps.state import (
    SEG_READS,
    SEG_WRITES,
    PushedObject,
    SceneState,
    adopt,
    carry_over,
    holding_segment,
    keep_names,
    points_of,
    seen_through,
    shared_segments,
    verified_segments,
)
from behaviours.steps.verify import nothing_to_split, split_call, verify_push

__all__ = [
    "PUSHED_STAGES",
    "SEG_READS",
    "SEG_WRITES",
    "STILL_THERE_M",
    "STILL_THERE_SHARE",
    "PushedObject",
    "SceneState",
    "adopt",
    "answer_call",
    "answered",
    "ask_call",
    "begin_track_call",
    "can_ask",
    "can_push",
    "capture_call",
    "carry_over",
    "check_done",
    "distinct_objects",
    "done",
    "free_destination",
    "give_up",
    "has_question",
    "holding_segment",
    "home_call",
    "keep_names",
    "known_objects",
    "lost_objects",
    "moved_something",
    "nothing_to_split",
    "pick_target",
    "points_of",
    "push_budget",
    "push_call",
    "push_points",
    "pushes_made",
    "pushes_moved",
    "pushes_tally",
    "questions_left",
    "rank_call",
    "scene_points",
    "seen_through",
    "segment_call",
    "shared_segments",
    "split_call",
    "start_dialog_call",
    "start_run",
    "still_there",
    "stop_call",
    "take_stock",
    "track_call",
    "track_target",
    "turn_from",
    "verified_segments",
    "verify_push",
]
