"""``interseg eval push``: segmentation by pushing, measured in the twin.

For each object of each scene (and each trial) the twin is reset, the head captures a frame,
and a push tracking session (:class:`~perception.push.session.PushSession`, the one the
perception service keeps per pushed object for the tree) generates hypotheses; the hypothesis
lying most on the object is pushed through the manipulation service's retry policy
(:func:`~manipulation.retry.push_with_retries`; later pushes push the tracked hypothesis). The
command's ``--help`` says what is measured; the modules:

- :mod:`.options`: the command line, parsed once into :class:`EvalPushConfig`, and the push
  pipeline it sets up from the application's configuration (:class:`PushSetup`);
- :mod:`.episode`: the twin with a scene, capturing and pushing (:class:`Episode`);
- :mod:`.trial`: one trial of one object, its pushes scored (:func:`run_trial`);
- :mod:`.table_one`: Table I, the learned object looked for in its test scenes;
- :mod:`.frames`: scoring against the ground truth, frames saved for offline replay;
- :mod:`.results`: the typed rows and summary, written as JSON with the keys earlier runs
  wrote, and Fig. 6;
- :mod:`.command`: the run itself (:func:`evaluate`), its progress lines and summary.

This package's names are imported from those modules when first used, so registering the
command (``interseg eval push --help``) loads none of the twin, OpenCV, SciPy or
scikit-learn.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

from behaviours.commands.eval_push.options import register as _register

__all__ = [
    "OPPOSITE_CAMERA",
    "Collected",
    "Episode",
    "EvalPushConfig",
    "EvalPushResult",
    "Fig6Point",
    "ObjectTrial",
    "PushRow",
    "PushSetup",
    "dump_overlay",
    "evaluate",
    "halve",
    "hidden_pixels",
    "jitter",
    "landed_on",
    "learned_view",
    "learned_view_tilt_xyzw",
    "learned_view_yaw_deg",
    "learning_pushes",
    "occluders",
    "out_of_reach",
    "pin_colours",
    "print_summary",
    "push_tally",
    "ratio_fp",
    "recognised",
    "recognition_trials",
    "register",
    "relocalisation_ok",
    "run",
    "run_trial",
    "same_look",
    "save_frame",
    "scenes",
    "start_on_object",
    "summarise",
    "table_one_scenes",
    "tally_line",
    "without_objects",
]


#: Each public name → the module of this package that defines it.
_WHERE = {
    "Collected": "results",
    "Episode": "episode",
    "EvalPushConfig": "options",
    "EvalPushResult": "results",
    "Fig6Point": "results",
    "OPPOSITE_CAMERA": "episode",
    "ObjectTrial": "results",
    "PushRow": "results",
    "PushSetup": "options",
    "dump_overlay": "frames",
    "evaluate": "command",
    "halve": "episode",
    "hidden_pixels": "episode",
    "jitter": "episode",
    "landed_on": "table_one",
    "learned_view": "table_one",
    "learned_view_tilt_xyzw": "table_one",
    "learned_view_yaw_deg": "table_one",
    "learning_pushes": "results",
    "occluders": "table_one",
    "out_of_reach": "results",
    "pin_colours": "table_one",
    "print_summary": "command",
    "progress_line": "command",
    "push_tally": "results",
    "ratio_fp": "frames",
    "recognised": "table_one",
    "recognition_trials": "table_one",
    "relocalisation_ok": "frames",
    "run_trial": "trial",
    "same_look": "table_one",
    "save_frame": "frames",
    "scenes": "episode",
    "start_on_object": "episode",
    "started_line": "command",
    "summarise": "results",
    "table_one_scenes": "table_one",
    "tally_line": "command",
    "without_objects": "table_one",
}


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def register(sub: Any) -> None:
    """Add the ``eval push`` command."""
    _register(sub, run)


def run(args: argparse.Namespace) -> int:
    """The command (:func:`.command.run`): run the evaluation of the parsed ``args``."""
    from behaviours.commands.eval_push.command import run as run_command

    return run_command(args)
