"""The arguments of ``interseg ranker train|eval`` (the handlers are in the package)."""

from __future__ import annotations

import argparse
from typing import Any

from behaviours.commands._common import (
    add_config_arg,
    intrinsics_text,
    path_text,
    seed,
    whole,
)
from behaviours.commands.ranker import SOURCES, TRAIN_OUT, TWIN_ROLE_FIRST

__all__ = ["add_parsers"]


def add_parsers(sub: Any) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """Add ``train`` and ``eval`` to the ``ranker`` sub-parsers; return their parsers."""
    t = _add_train(sub)
    e = _add_eval(sub)
    for q in (t, e):
        _add_example_args(q)
    return t, e


def _add_train(sub: Any) -> argparse.ArgumentParser:
    """``ranker train`` and its own flags."""
    t: argparse.ArgumentParser = sub.add_parser(
        "train",
        help="fit, calibrate and measure the ranker on held-out data, and save it "
        f"(default: ./{TRAIN_OUT}; --replace-shipped to replace the shipped model)",
    )
    t.add_argument(
        "data",
        nargs="*",
        metavar="DATA",
        help="labelled frames / folders, split by scene: of every 5, 3 train, 1 calibrates, "
        "1 is held out (default: $INTERSEG_DATA/mosd-learn)",
    )
    t.add_argument(
        "--out", type=path_text, metavar="FILE", help=f"model file (default: ./{TRAIN_OUT})"
    )
    t.add_argument(
        "--replace-shipped",
        action="store_true",
        help="write the model over the shipped one (perception/models/ranker.json)",
    )
    t.add_argument(
        "--held-out",
        nargs="+",
        metavar="DATA",
        help="more labelled frames, held out only (default: none)",
    )
    t.add_argument(
        "--twin",
        type=whole(0),
        default=60,
        metavar="N",
        help="random twin scenes to train on; the twin and the real frames weigh the same in "
        "total (default: 60)",
    )
    t.add_argument(
        "--twin-calibration",
        type=whole(0),
        default=60,
        metavar="N",
        help="random twin scenes to calibrate on (default: 60)",
    )
    t.add_argument(
        "--twin-held-out",
        type=whole(0),
        default=150,
        metavar="N",
        help="random twin scenes held out to measure the calibration on (default: 150)",
    )
    t.add_argument(
        "--plot",
        type=path_text,
        metavar="FILE.png",
        help="write the held-out reliability diagram (default: not)",
    )
    t.add_argument(
        "--calibration",
        choices=("calibration-split", "out-of-fold"),
        default="calibration-split",
        help="how the probabilities are calibrated: a sigmoid on the calibration frames and "
        "twin scenes, or (out-of-fold) the SVM trained on those too and its map fitted on its "
        "own decision values with each scene category left out (default: calibration-split)",
    )
    return t


def _add_eval(sub: Any) -> argparse.ArgumentParser:
    """``ranker eval`` and its own flags."""
    e: argparse.ArgumentParser = sub.add_parser(
        "eval",
        help="ROC AUC over random splits; a model's held-out AUC, ECE and reliability diagram",
    )
    e.add_argument("data", nargs="+", metavar="DATA", help="labelled frames / folders")
    e.add_argument(
        "--json",
        type=path_text,
        metavar="FILE",
        help="write {'auc': a, 'splits': [...]} here (default: not)",
    )
    e.add_argument("--splits", type=whole(1), default=5, help="random splits (default: 5)")
    e.add_argument(
        "--train", type=whole(1), default=50, help="training examples per split (default: 50)"
    )
    e.add_argument(
        "--unbalanced",
        action="store_true",
        help="draw the training examples at random (default: half wrong, half correct)",
    )
    e.add_argument(
        "--twin",
        type=whole(0),
        default=0,
        metavar="N",
        help="also train on N random twin scenes and test on the real data (and, with "
        "--by category, train every leave-category-out ranker on them too; default: 0)",
    )
    e.add_argument(
        "--by",
        choices=("category",),
        help="leave-category-out: per scene category of DATA, train on the others and report "
        "ROC AUC and ECE on it (default: off)",
    )
    e.add_argument(
        "--model",
        type=path_text,
        metavar="FILE",
        help="model measured on held-out data (default: the shipped one)",
    )
    e.add_argument(
        "--held-out-twin",
        type=whole(0),
        default=150,
        metavar="N",
        help="twin scenes the model never saw to measure it on, rendered once (seconds each) "
        "and kept for the next run (see --cache); 0: none (default: 150)",
    )
    e.add_argument(
        "--held-out-twin-seed",
        type=seed,
        metavar="RANGE",
        help="their seed range (default: the model's recorded held-out range)",
    )
    e.add_argument(
        "--plot",
        type=path_text,
        metavar="FILE.png",
        help="reliability diagram of the held-out sets; two more go beside it: their ROC "
        "curves as FILE.roc.png and, with --by category, FILE.by-category.png (default: "
        "beside --json, when given)",
    )
    return e


def _add_example_args(q: argparse.ArgumentParser) -> None:
    """The flags of both: which segments, the example cache, intrinsics, tuning."""
    q.add_argument(
        "--source",
        choices=SOURCES,
        default="both",
        help="segments to learn from: the segmenter's, ground-truth hypotheses, or both "
        "(default: both)",
    )
    q.add_argument(
        "--cache",
        type=path_text,
        metavar="FILE.npz",
        help="reuse / store computed examples, the twin's beside it as FILE.twin-ROLE.npz "
        "(default: real examples computed again, twin ones kept in ~/.cache/interseg)",
    )
    q.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        metavar="FX,FY,CX,CY",
        help="for RGB-D frames without intrinsics.json (OCID: 615,615,320,240; default: the "
        "frame's intrinsics.json)",
    )
    q.add_argument(
        "--no-tune",
        dest="tune",
        action="store_false",
        help="keep the default C and gamma (default: chosen by cross-validation on the "
        "training examples)",
    )
    q.add_argument(
        "--twin-range",
        type=seed,
        metavar="RANGE",
        help="take the twin scenes of every role from seed range RANGE (seeds RANGE·1000 + k): "
        f"training from its scene {TWIN_ROLE_FIRST['train']}, calibration from "
        f"{TWIN_ROLE_FIRST['calibration']}, held out from {TWIN_ROLE_FIRST['held_out']} "
        "(default: ranges 0, 1 and 2, one a role)",
    )
    add_config_arg(
        q, "its perception.segment (the segmenter the examples come from) and sim sections"
    )
