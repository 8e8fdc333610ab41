"""``interseg ask INPUT``: segment a recorded frame by talking with a person.

The frame is segmented, the scene analysis asks about it, and the dialog system talks with
the person — typed, or spoken with ``--voice`` — until they confirm the scene, or the dialog
gives up; then ``labels.png``, ``segments.json`` (with the dialog's transcript) and
``overlay.png`` are written. When stdin is not a terminal one utterance is read per line, so
sessions can be scripted; robot lines are printed as ``robot: …``. ``--log FILE.jsonl``
writes every act of both sides, one JSON object a line.

This module also registers the ``oracle-speech`` interactor of ``interseg eval``: the
ground-truth oracle decides what the person means, :mod:`dialog.simulated_speaker` says it in
varied words, and the whole dialog chain (interpreter, contextualizer, action manager)
turns it back into an act for the scene analysis.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import IO, Any

import numpy as np

from behaviours.commands._common import (
    add_config_arg,
    intrinsics_text,
    number,
    output_dir,
    output_file,
    path_arg,
    positive_seconds,
    whole,
)
from bus.acts import ActKind, DialogAct, ObjectRef
from bus.errors import InputError
from bus.wording import counted
from dialog.console import CONSOLE
from dialog.session import DialogSession, LogEntry
from dialog.simulated_speaker import SimulatedSpeaker, SpeakerConfig
from perception.types import Segmentation

log = logging.getLogger(__name__)


def scene_refs(seg: Segmentation) -> list[ObjectRef]:
    """:func:`perception.attributes.scene_refs`, imported when first called (it loads OpenCV,
    which ``ask --help`` must not)."""
    from perception.attributes import scene_refs as refs

    return refs(seg)


def nameable_segments(seg: Segmentation) -> set[int]:
    """The segments words can tell apart: a colour and no other segment with the same
    colour, place and size words (:func:`perception.attributes.scene_refs`)."""
    refs = scene_refs(seg)
    words = [(r.color, r.place, r.size) for r in refs]
    return {
        r.id
        for r, w in zip(refs, words, strict=True)
        if r.id is not None and r.color is not None and words.count(w) == 1
    }


class SpeakingOracle:
    """The eval's ground-truth oracle, speaking through the full dialog chain.

    Asked about a wrong merge, it names a mistake among the segments its words can tell
    apart (:func:`nameable_segments`) first, as a speaking person would.

    Args:
        gt: (N,) int32 ground-truth object of every cloud point (0 = none).
        seed: the speaker's random seed.
        max_attempts: utterances per question (rephrasing after "sorry, I did not
            understand", answering "which one do you mean?").
    """

    def __init__(self, gt: np.ndarray, seed: int = 0, max_attempts: int = 4) -> None:
        from perception.oracle import Oracle

        self.oracle = Oracle(gt, nameable=nameable_segments)
        self.speaker = SimulatedSpeaker(SpeakerConfig(seed=seed))
        self.session = DialogSession()
        self.max_attempts = max_attempts
        self._seg: Segmentation | None = None
        self.utterances: list[str] = []

    def __call__(self, act: DialogAct, seg: Segmentation) -> DialogAct | None:
        """The person's answer to the analysis' act (segments by id), or None."""
        if seg is not self._seg:
            self._seg = seg
            self.session.from_analysis([DialogAct(ActKind.SCENE, objects=scene_refs(seg))])
        said = self.session.from_analysis([act])
        for u in said:
            self.session.delivered(u)
        intended = self.oracle.answer(act, seg)
        if intended is None:
            return None
        robot = said[-1].act if said else None
        refs = scene_refs(seg)
        for attempt in range(self.max_attempts):
            text = self.speaker.say(
                intended,
                robot,
                refs,
                plain=attempt > 0 and not (robot is not None and len(robot.objects) >= 2),
            )
            self.utterances.append(text)
            turn = self.session.hear_text(text)
            for u in turn.utterances:
                self.session.delivered(u)
            log.debug(
                "oracle-speech: asked %s; meant %s; said %r; heard %s; robot %r",
                _act_text(act),
                _act_text(intended),
                text,
                [_act_text(a) for a in turn.to_analysis] or "nothing for the analysis",
                [u.text for u in turn.utterances],
            )
            if turn.gave_up:
                # "sorry, I will leave it as it is": this question is closed, not the dialog
                return left_as_it_is(act)
            if turn.to_analysis:
                out = turn.to_analysis[0]
                out.speaker = "user"
                return out
            questions = [u.act for u in turn.utterances if u.act.kind != ActKind.NEG_FEEDBACK]
            if questions:
                robot = questions[-1]
        return left_as_it_is(act)


def _act_text(act: DialogAct) -> str:
    """An act and its arguments in one line (for the log)."""
    return f"{act.kind.value} {act.args()}"


def left_as_it_is(question: DialogAct) -> DialogAct | None:
    """What the scene analysis is told when the dialog gave up on ``question``: a split or
    merge proposal is left as it is (the segment or pair is not asked about again and the
    next one is), as a refusal would; any other question ends the dialog (None)."""
    single = question.kind == ActKind.REQUEST_RESEGMENT and len(question.objects) < 2
    if (single and question.relation is None) or question.kind == ActKind.REQUEST_MERGE:
        return DialogAct(ActKind.NEG_FEEDBACK, speaker="user", text="(given up: left as it is)")
    return None


def _speaking_factory(gt: np.ndarray) -> Any:
    return SpeakingOracle(gt, seed=int(np.count_nonzero(gt)) % 9973)


def _register_interactor() -> None:
    try:
        from behaviours.commands.eval import register_interactor
    except ImportError:  # the eval command is not part of this build
        log.debug("no eval command: oracle-speech not registered")
        return
    register_interactor("oracle-speech", _speaking_factory)


_register_interactor()


class _JsonLog:
    def __init__(self, fh: IO[str]) -> None:
        self.fh = fh

    def __call__(self, entry: LogEntry) -> None:
        self.fh.write(json.dumps(entry.to_json()) + "\n")
        self.fh.flush()


def run(args: argparse.Namespace) -> int:
    """Segment ``args.input``, talk until confirmed, write the results."""
    import cv2

    from behaviours.commands.segment import overlay, segments_json
    from behaviours.config import load_config
    from dialog.runner import converse
    from hw.replay import Intrinsics, load_frame
    from perception.analysis import SceneAnalysis
    from perception.ranker import load_default
    from perception.segment import segment_frame

    cfg = load_config(args.config)  # checked before anything is read or written
    args.voice = bool(args.voice or cfg.dialog.voice)
    if args.enrol and not (args.voice or args.audio_in or args.speech_out is not None):
        raise InputError("--enrol adapts the speech recognizer: use it with --voice or --audio-in")
    output_dir(args.out, "--out")
    if args.log is not None:
        output_file(args.log, "--log")
    frame = load_frame(args.input, Intrinsics.parse(args.intrinsics) if args.intrinsics else None)
    t0 = time.perf_counter()
    seg = segment_frame(frame, cfg.perception.segment)
    seconds = time.perf_counter() - t0
    if seg.n_segments == 0:
        return _empty_table(args, frame, seg, seconds)
    analysis = SceneAnalysis(seg, load_default().rank)
    speech = None
    adapted = False
    if args.audio_in or args.speech_out is not None:
        args.voice = True
    if args.voice:
        from dialog.recognizer import SpeechConfig, SpeechRecognizer

        speech = SpeechRecognizer(config=SpeechConfig.enrolled() if args.enrol else None)
    session = DialogSession(speech=speech)
    log_fh = open(args.log, "w", encoding="utf-8") if args.log else None  # noqa: SIM115
    if log_fh is not None:
        session.listeners.append(_JsonLog(log_fh))
    result = None
    try:
        channel, adapted = _channel(args, speech, cfg.dialog.word_delay_s)
        result = converse(session, analysis, channel, answer_timeout_s=args.timeout)
    finally:
        if log_fh is not None:
            log_fh.close()
        # the results are written whatever ended the session (even a device error)
        final = analysis.seg
        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        labels = final.label_image()
        cv2.imwrite(str(out / "labels.png"), labels)
        info = segments_json(final, seconds, str(args.input))
        info["dialog"] = {
            "confirmed": bool(result is not None and result.confirmed and analysis.done),
            "ended": result.reason if result is not None else "error",
            "turns": result.turns if result is not None else None,
            "operations": [op.kind for op in analysis.operations],
            # every line of both sides: the robot's words, each answer as typed or heard
            # (NotUnderstood when it was not understood)
            "transcript": [e.to_json() for e in session.log],
        }
        if args.voice:
            info["dialog"]["speaker_adapted"] = adapted
        (out / "segments.json").write_text(json.dumps(info, indent=2) + "\n")
        cv2.imwrite(str(out / "overlay.png"), overlay(frame.rgb, labels))
    assert result is not None
    CONSOLE.line(
        sys.stdout,
        f"{args.input}: {counted(final.n_segments, 'segment')} ({result.reason}) → "
        f"{out / 'labels.png'}, {out / 'segments.json'}, {out / 'overlay.png'}",
    )
    return 0


def _empty_table(args: argparse.Namespace, frame: Any, seg: Segmentation, seconds: float) -> int:
    """Nothing on the table: say so, write the (empty) results, and end cleanly."""
    import cv2

    from behaviours.commands.segment import overlay, segments_json

    text = "I do not see any object on the table."
    CONSOLE.line(sys.stdout, f"robot: {text}")  # the one writer of the terminal, as in a dialog
    said = {"t": 0.0, "speaker": "robot", "text": text, "act": "Scene", "args": {"nobjects": 0}}
    if args.log is not None:
        args.log.write_text(json.dumps(said) + "\n")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    labels = seg.label_image()
    cv2.imwrite(str(out / "labels.png"), labels)
    info = segments_json(seg, seconds, str(args.input))
    info["dialog"] = {
        "confirmed": False,
        "ended": "empty table",
        "turns": 0,
        "operations": [],
        "transcript": [said],
    }
    (out / "segments.json").write_text(json.dumps(info, indent=2) + "\n")
    cv2.imwrite(str(out / "overlay.png"), overlay(frame.rgb, labels))
    CONSOLE.line(sys.stdout, f"{args.input}: no object on the table → {out / 'segments.json'}")
    return 0


def _channel(args: argparse.Namespace, speech: Any, word_delay_s: float) -> tuple[Any, bool]:
    """The channel to the person — voice (after the enrolment, with ``--enrol``) or text,
    the robot's words ``--word-delay`` (else ``word_delay_s``) apart on a terminal — and
    whether the recognizer adapted to the speaker."""
    from dialog.runner import LineSource, TextChannel

    if args.voice:
        assert speech is not None
        channel: Any = _voice_channel(args, speech)
        if not args.enrol:
            return channel, False
        from dialog.adapt import ENROL_PROMPTS
        from dialog.runner import enrol_speaker

        return channel, enrol_speaker(channel, ENROL_PROMPTS, args.timeout)
    tty = sys.stdin.isatty()
    delay = args.word_delay if args.word_delay is not None else (word_delay_s if tty else 0.0)
    # piped answers are echoed as "user: …" lines, as `session` does
    text = TextChannel(sys.stdout, LineSource(sys.stdin), word_delay_s=delay, echo_user=not tty)
    return text, False


def _voice_channel(args: argparse.Namespace, speech: Any) -> Any:
    """Loudspeaker + microphone, or the recorded stand-ins of :mod:`dialog.recorded`."""
    from dialog.runner import VoiceChannel
    from dialog.speech import Microphone, SpeechOutput, Voice

    if not args.audio_in and args.speech_out is None:
        live = Microphone(device=args.mic)
        return VoiceChannel(SpeechOutput(Voice()), live, speech, sys.stdout)
    from dialog.recorded import AudioClock, FileSpeechOutput, RecordedMicrophone, load_recordings

    if not args.audio_in:
        raise InputError("--speech-out without a microphone: give the answers with --audio-in")
    barge = frozenset(args.audio_in[i - 1] for i in args.barge_in if 0 < i <= len(args.audio_in))
    recordings = load_recordings(list(args.audio_in), barge)
    clock = AudioClock()
    out = FileSpeechOutput(clock, Voice(), args.speech_out)
    mic = RecordedMicrophone(recordings, clock, out)
    return VoiceChannel(out, mic, speech, sys.stdout)


def register(sub: Any) -> None:
    """Add the ``ask`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "ask",
        help="segment a recorded frame by talking with a person (typed or --voice)",
        description="Segment one recorded frame (.pcd or RGB-D folder), then talk with the "
        "person until they confirm the scene; writes labels.png, segments.json, overlay.png. "
        "Without a terminal on stdin, one utterance is read per line.",
    )
    p.add_argument("input", type=path_arg, help="a .pcd file or an RGB-D frame")
    p.add_argument(
        "--out",
        type=path_arg,
        default=Path("ask-out"),
        metavar="DIR",
        help="output folder (default: %(default)s)",
    )
    p.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        metavar="FX,FY,CX,CY",
        help="camera intrinsics of an RGB-D frame without intrinsics.json (OCID: 615,615,320,240; "
        "default: the frame's intrinsics.json)",
    )
    _add_voice_args(p)
    p.add_argument(
        "--log", type=path_arg, help="write every act as JSON lines to this file (default: not)"
    )
    p.add_argument(
        "--timeout",
        type=positive_seconds,
        default=60.0,
        help="seconds to wait for an answer (default: %(default)s)",
    )
    p.add_argument(
        "--word-delay",
        type=number(0, 5, unit="seconds"),
        default=None,
        help="seconds between streamed robot words (default: the config's dialog.word_delay_s, "
        "0.04, on a terminal, else 0)",
    )
    add_config_arg(
        p, "its perception.segment and dialog (voice, word_delay_s) sections, as session's"
    )
    p.set_defaults(func=run)


def _add_voice_args(p: argparse.ArgumentParser) -> None:
    """``ask``'s speech flags: the voice, the microphone or recordings, the enrolment."""
    p.add_argument("--voice", action="store_true", help="speak (espeak-ng) and listen (mic)")
    p.add_argument(
        "--mic",
        metavar="DEVICE",
        help="ALSA capture device for --voice (arecord -D, e.g. plughw:1; `arecord -L` lists them; "
        "default: ALSA's default device)",
    )
    p.add_argument(
        "--audio-in",
        type=path_arg,
        nargs="+",
        metavar="WAV",
        help="the person's answers as recordings, one per turn, instead of the microphone "
        "(implies --voice; each starts after the robot stops talking; default: the microphone)",
    )
    p.add_argument(
        "--barge-in",
        type=whole(1),
        nargs="+",
        default=[],
        metavar="K",
        help="with --audio-in: the K-th recordings (1-based) start while the robot talks "
        "(default: none, each after the robot stops)",
    )
    p.add_argument(
        "--speech-out",
        type=path_arg,
        metavar="DIR",
        help="write the robot's speech as WAV files here instead of playing it (default: played)",
    )
    p.add_argument(
        "--enrol",
        action="store_true",
        help="with --voice: the person first reads 3 prompted sentences, and the recognizer "
        "adapts to their voice (MLLR; needs the Debian packages sphinxtrain, sphinxbase-utils, "
        "pocketsphinx; with --audio-in the first 3 recordings are the readings); an answer "
        "the dialog did not expect is then also decoded against the whole grammar",
    )
