"""A scene with nothing segmented: the robot asks whether the table is empty."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from dialog_helpers import fake_segmentation

from behaviours.commands.ask import SpeakingOracle
from bus.acts import ActKind, DialogAct
from bus.errors import ConfigError
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.vocalizer import Vocalizer
from perception.analysis import SceneAnalysis, run_dialog
from perception.metrics import METRIC_NAMES
from perception.segment import make_segmentation


def _empty_segmentation():  # type: ignore[no-untyped-def]
    seg = fake_segmentation(["red"])
    return make_segmentation(seg.cloud, np.zeros(len(seg.cloud), np.int32))


def test_robot_asks_whether_the_table_is_empty() -> None:
    text = Vocalizer().say(DialogAct(ActKind.CHECK_SCENE, nobjects=0)).text
    assert text == "I don't see any object — is the table empty?"


def test_answers_to_the_empty_table_question() -> None:
    interp = Interpreter()
    for said, kind, n in [
        ("yes", ActKind.CONFIRM_SCENE, None),
        ("yes, it is empty", ActKind.CONFIRM_SCENE, None),
        ("there is nothing on it", ActKind.CONFIRM_SCENE, None),
        ("no, there are two objects", ActKind.ASSERT_SCENE, 2),
        ("no, there is one", ActKind.ASSERT_SCENE, 1),
        ("no", ActKind.NEG_FEEDBACK, None),
    ]:
        c = Contextualizer()
        c.robot_said(DialogAct(ActKind.CHECK_SCENE, nobjects=0), 9, 9, 9)
        act = c.contextualize(interp.interpret(tokenize(said)), said)
        assert act is not None and (act.kind, act.nobjects) == (kind, n), said


def test_oracle_speech_talks_about_an_empty_scene() -> None:
    seg = _empty_segmentation()
    assert seg.segments == []
    gt = np.zeros(len(seg.cloud), np.int32)
    oracle = SpeakingOracle(gt)
    outcome = run_dialog(SceneAnalysis(seg, lambda s: []), oracle, max_questions=3)
    assert outcome.questions >= 1
    asked = [a for a in outcome.acts if a.kind == ActKind.CHECK_SCENE]
    assert asked and asked[0].nobjects == 0
    assert oracle.utterances


def test_one_failing_scene_does_not_stop_the_evaluation(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import behaviours.commands.eval as ev
    import perception.ranker

    def evaluate(scene: str, *args: object, **kw: object) -> ev.SceneResult:
        if scene == "bad":
            raise ConfigError("the grammar has no phrase that says Number(value:0)")
        f = dict.fromkeys(METRIC_NAMES, 1.0)
        return ev.SceneResult(scene, f, f, f, 1, True, 1, 1, 1, 1, {"segment": 0.1}, [], None, None)

    monkeypatch.setattr(ev, "list_scenes", lambda data: ["bad", "good"])
    monkeypatch.setattr(ev, "load_scene", lambda path, intrinsics=None: path)
    monkeypatch.setattr(ev, "evaluate_scene", evaluate)
    monkeypatch.setattr(perception.ranker, "load_default", lambda: argparse.Namespace(rank=None))
    args = argparse.Namespace(
        data=["x"],
        interact="oracle-speech",
        max_questions=3,
        json=None,
        images=None,
        model=None,
        intrinsics=None,
        config=None,
        by=None,
    )
    assert ev.run_eval(args) == 0
    err = capsys.readouterr().err
    assert "bad: failed: ConfigError: the grammar has no phrase" in err
    assert "good:" in err


@pytest.mark.slow
def test_eval_offers_oracle_speech_without_the_ask_command_imported() -> None:
    # `interseg eval --interact oracle-speech` runs in a process where only the eval command
    # was imported: the interactor must be registered there too
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys; from behaviours.commands.eval import interactor_names; "
        "sys.exit(0 if 'oracle-speech' in interactor_names() else 1)"
    )
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, timeout=60, check=False)
    assert done.returncode == 0


@pytest.mark.slow
def test_robot_says_every_count_it_may_see_and_reads_it_back() -> None:
    # a cluttered, over-segmented scene has tens of segments (mOSD complex: 17-20): the
    # robot must say the count, and the person's answer with it must be understood
    from dialog.phrases import MAX_SAID_NUMBER

    interp = Interpreter()
    voc = Vocalizer()
    for n in range(1, MAX_SAID_NUMBER + 1):
        text = voc.say(DialogAct(ActKind.CHECK_SCENE, nobjects=n)).text
        said = text.removeprefix("I think ").rstrip(".")
        for answer in (f"no, {said}", f"no, there are {n} objects"):
            c = Contextualizer()
            c.robot_said(DialogAct(ActKind.CHECK_SCENE, nobjects=n + 1), 9, 9, 9)
            act = c.contextualize(interp.interpret(tokenize(answer)), answer)
            assert act is not None and (act.kind, act.nobjects) == (ActKind.ASSERT_SCENE, n), answer


def test_a_speaking_person_can_name_only_the_segments_words_tell_apart() -> None:
    from behaviours.commands.ask import nameable_segments

    seg = fake_segmentation(["red"] * 5 + ["green"])
    # five reds in a row: leftmost, middle and rightmost have place words, the two between
    # them their order ("the second red one from the left"); the green one its colour
    assert nameable_segments(seg) == {1, 2, 3, 4, 5, 6}
