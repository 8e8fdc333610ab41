"""Barge-in, the threaded runner, and the conversation loop's endings."""

from __future__ import annotations

import io
import os

from dialog_helpers import FakeOps, fake_segmentation

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.iu import IU, Edit, EditType, Pipeline
from dialog.modules import InterpreterModule, TypedRecognizerModule
from dialog.payloads import Hypothesis, TextLine
from dialog.runner import EOF, LineSource, ScriptChannel, TextChannel, ThreadedRunner, converse
from dialog.session import DialogSession
from perception.analysis import SceneAnalysis


class _TypesAfter:
    """A line source where the person starts typing after ``k`` streamed words."""

    def __init__(self, k: int) -> None:
        self.k = k
        self.checks = 0

    def arrived_after(self, t: float) -> bool:
        self.checks += 1
        return self.checks > self.k


def test_text_barge_in_cuts_the_robot_off_and_the_context_knows() -> None:
    s = DialogSession()
    acts = [
        DialogAct(ActKind.SCENE, objects=[ObjectRef(id=1, color="green")]),
        DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
    ]
    (u,) = s.from_analysis(acts)
    out = io.StringIO()
    channel = TextChannel(out, _TypesAfter(3), word_delay_s=1e-4)  # type: ignore[arg-type]
    n = channel.say(u)
    assert n == 3 < len(u.words)
    assert out.getvalue() == "robot: so should I …\n"
    s.delivered(u, n)
    assert s.log[-1].text == "so should i …"
    turn = s.hear_text("yes")  # a yes to a question it did not hear in full …
    assert turn.user is not None and turn.user.kind == ActKind.POS_FEEDBACK
    assert not turn.to_analysis  # … is not forwarded: the question is asked again
    assert turn.utterances[0].text == "So, should I split the green segment?"


def test_line_source_scripted_lines_do_not_barge_in() -> None:
    r, w = os.pipe()
    with os.fdopen(w, "w") as fw:
        fw.write("yes\nno\n")
    with os.fdopen(r) as fr:
        src = LineSource(fr)
        assert src.get(5.0) == "yes"
        assert not src.arrived_after(1e12)
        assert src.get(5.0) == "no"
        assert src.get(5.0) is EOF


def test_line_source_times_out_on_silence() -> None:
    r, w = os.pipe()
    with os.fdopen(r) as fr:
        src = LineSource(fr)
        assert src.get(0.05) is None
        os.close(w)
        assert src.get(5.0) is EOF


def test_threaded_runner_matches_the_synchronous_pipeline() -> None:
    def run_sync() -> list[str]:
        p = Pipeline([TypedRecognizerModule(), InterpreterModule()])
        out = p.push([Edit(EditType.ADD, IU(TextLine("no, the yellow one"), "t"))])
        return [
            str(e.iu.payload.interp)
            for e in out
            if isinstance(e.iu.payload, Hypothesis) and e.type == EditType.COMMIT
        ]

    runner = ThreadedRunner([TypedRecognizerModule(), InterpreterModule()])
    try:
        runner.push([Edit(EditType.ADD, IU(TextLine("no, the yellow one"), "t"))])
        assert runner.wait_idle(30.0)
        got = []
        while not runner.output.empty():
            e = runner.output.get()
            if isinstance(e.iu.payload, Hypothesis) and e.type == EditType.COMMIT:
                got.append(str(e.iu.payload.interp))
    finally:
        runner.close()
    assert got == run_sync() == ["No Object(color:Yellow)"]


def _analysis(colors: list[str]) -> SceneAnalysis:
    seg = fake_segmentation(colors)
    return SceneAnalysis(seg, lambda s: [(i.id, 0.5) for i in s.segments], FakeOps())


def test_end_of_input_ends_the_session() -> None:
    sa = _analysis(["green", "yellow"])
    ch = ScriptChannel(["no there are three objects"])
    res = converse(DialogSession(), sa, ch)
    assert res.reason == "end_of_input" and not res.confirmed and res.turns == 1


def test_silence_times_out() -> None:
    sa = _analysis(["green", "yellow"])
    s = DialogSession()
    ch = ScriptChannel([None, None])
    res = converse(s, sa, ch, answer_timeout_s=0.01)
    assert res.reason == "silence"
    assert [e.act for e in s.log if e.speaker == "user"] == ["NoAnswer", "NoAnswer"]
    assert ch.said[-1] == "Sorry, I will leave it as it is."


def test_fewer_objects_than_segments_leads_to_a_merge_question() -> None:
    sa = _analysis(["red", "blue", "green"])
    ch = ScriptChannel(["no, there are two objects", "yes", "yes"])
    res = converse(DialogSession(), sa, ch)
    assert ch.said[0] == "I think there are three objects."
    assert ch.said[1].endswith("one object?")
    assert res.confirmed and [op.kind for op in sa.operations] == ["merge"]


def test_bad_input_reprompts_then_gives_up_with_results() -> None:
    sa = _analysis(["green", "yellow"])
    ch = ScriptChannel(["blah", "qwerty uiop", "zzz"])
    res = converse(DialogSession(), sa, ch)
    assert ch.said[1].startswith("Sorry, I did not understand.")
    # the scene is left as it is: not confirmed, and the person is not thanked
    assert res.reason == "gave_up" and not res.confirmed and not sa.done
    assert ch.said[-1] == "Sorry, I will leave it as it is."
    assert not any("thank" in line.lower() for line in ch.said)


class _LogsMidLine:
    """A line source that never has a line; at the second word another thread (the tree's
    progress printer) writes a whole line to the same terminal."""

    def __init__(self, out: io.StringIO) -> None:
        self.out = out
        self.checks = 0

    def arrived_after(self, t: float) -> bool:
        import threading

        from dialog.console import CONSOLE

        self.checks += 1
        if self.checks == 2:
            th = threading.Thread(target=CONSOLE.line, args=(self.out, "[   3.2 s] ok   Start"))
            th.start()
            th.join(1.0)
        return False


def test_a_progress_line_never_lands_inside_a_streamed_robot_line() -> None:
    s = DialogSession()
    (u,) = s.from_analysis([DialogAct(ActKind.CHECK_SCENE, nobjects=3)])
    out = io.StringIO()
    channel = TextChannel(out, _LogsMidLine(out), word_delay_s=1e-4)  # type: ignore[arg-type]
    assert channel.say(u) == len(u.words)
    lines = out.getvalue().splitlines()
    assert lines == [f"robot: {' '.join('I' if w == 'i' else w for w in u.words)}", lines[1]]
    assert lines[1] == "[   3.2 s] ok   Start"
