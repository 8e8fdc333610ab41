"""``interseg ask --voice`` with recorded answers: the whole spoken chain on a real frame.

The answers are synthesised with espeak-ng and played as the microphone by
:mod:`dialog.recorded`; skips without espeak-ng or the data.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from behaviours.cli import main
from bus.errors import InputError
from dialog.adapt import missing_tools
from dialog.speech import Voice, espeak_available, synthesize

needs_espeak = pytest.mark.skipif(not espeak_available(), reason="espeak-ng not installed")
needs_sphinxtrain = pytest.mark.skipif(
    bool(missing_tools()),
    reason="sphinxtrain / sphinxbase-utils / pocketsphinx (Debian) not installed",
)


def _answers(tmp: Path, texts: list[str]) -> list[Path]:
    out = []
    for k, t in enumerate(texts):
        p = tmp / f"answer{k + 1}.wav"
        p.write_bytes(synthesize(t, Voice("en-us", 150)))
        out.append(p)
    return out


def _frame(data_root: Path) -> Path:
    frame = data_root / "mosd-learn" / "learn20.pcd"
    if not frame.exists():
        pytest.skip(f"{frame} not found")
    return frame


@needs_espeak
@pytest.mark.slow
def test_ask_by_voice_from_recorded_answers(data_root: Path, tmp_path: Path) -> None:
    frame = _frame(data_root)
    wavs = _answers(tmp_path, ["no there are three objects", "yes", "yes", "yes", "yes"])
    log = tmp_path / "ask.jsonl"
    speech = tmp_path / "robot"
    argv = ["ask", str(frame), "--out", str(tmp_path / "out"), "--log", str(log)]
    code = main([*argv, "--audio-in", *map(str, wavs), "--speech-out", str(speech)])
    assert code == 0
    entries = [json.loads(line) for line in log.read_text().splitlines()]
    user = [e for e in entries if e["speaker"] == "user"]
    assert user[0]["text"] == "no there are three objects"
    assert user[0]["act"] == "AssertScene" and user[0]["args"] == {"nobjects": 3}
    assert entries[-1] == {**entries[-1], "speaker": "robot", "act": "ConfirmScene"}
    info = json.loads((tmp_path / "out" / "segments.json").read_text())
    assert info["dialog"]["confirmed"] is True
    robot = [e for e in entries if e["speaker"] == "robot"]
    assert len(sorted(speech.glob("*.wav"))) == len(robot)  # every robot line was spoken


@needs_espeak
@pytest.mark.slow
def test_a_recorded_barge_in_cuts_the_robot_off(data_root: Path, tmp_path: Path) -> None:
    frame = _frame(data_root)
    wavs = _answers(tmp_path, ["no there are three objects", "yes", "yes", "yes"])
    log = tmp_path / "ask.jsonl"
    argv = ["ask", str(frame), "--out", str(tmp_path / "out"), "--log", str(log)]
    assert main([*argv, "--audio-in", *map(str, wavs), "--barge-in", "1"]) == 0
    entries = [json.loads(line) for line in log.read_text().splitlines()]
    first = entries[0]
    assert first["speaker"] == "robot" and first["text"].endswith("…")  # cut off
    assert entries[1]["speaker"] == "user" and entries[1]["act"] == "AssertScene"


@needs_espeak
@needs_sphinxtrain
@pytest.mark.slow
def test_ask_enrols_the_speaker_from_the_first_recordings(data_root: Path, tmp_path: Path) -> None:
    from dialog.adapt import ENROL_PROMPTS

    frame = _frame(data_root)
    answers = ["no there are three objects", "yes", "yes", "yes", "yes"]
    wavs = _answers(tmp_path, [*ENROL_PROMPTS, *answers])
    log = tmp_path / "ask.jsonl"
    argv = ["ask", str(frame), "--out", str(tmp_path / "out"), "--log", str(log), "--enrol"]
    assert main([*argv, "--audio-in", *map(str, wavs)]) == 0
    info = json.loads((tmp_path / "out" / "segments.json").read_text())
    assert info["dialog"]["speaker_adapted"] is True
    assert info["dialog"]["confirmed"] is True
    entries = [json.loads(line) for line in log.read_text().splitlines()]
    user = [e for e in entries if e["speaker"] == "user"]
    # the readings are not dialog turns: the first turn is the first answer
    assert user[0]["act"] == "AssertScene" and user[0]["args"] == {"nobjects": 3}


@pytest.mark.slow
@needs_espeak
def test_enrolment_stops_on_silence_and_the_session_goes_on_unadapted() -> None:
    import io

    from dialog.recognizer import SpeechConfig, SpeechRecognizer
    from dialog.recorded import AudioClock, FileSpeechOutput, RecordedMicrophone
    from dialog.runner import VoiceChannel, enrol_speaker

    clock = AudioClock()
    out = FileSpeechOutput(clock)
    mic = RecordedMicrophone([], clock, out)
    rec = SpeechRecognizer(config=SpeechConfig(mllr=True))
    printed = io.StringIO()
    channel = VoiceChannel(out, mic, rec, printed)
    assert enrol_speaker(channel, ("the red one", "yes"), timeout_s=1.0) is False
    assert rec.mllr_path is None
    assert "robot: Please say: the red one." in printed.getvalue()
    assert "yes" not in printed.getvalue()  # stopped at the first prompt


def test_enrol_without_a_voice_is_refused(
    data_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    frame = _frame(data_root)
    assert main(["ask", str(frame), "--out", str(tmp_path / "out"), "--enrol"]) != 0
    assert "--enrol" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before anything was done


@needs_espeak
def test_recorded_microphone_plays_answers_after_the_robot_then_ends() -> None:
    from dialog.recorded import AudioClock, FileSpeechOutput, RecordedMicrophone, Recording
    from dialog.speech import is_speech

    clock = AudioClock()
    out = FileSpeechOutput(clock)
    tone = (8000 * np.sin(np.arange(8000) * 0.3)).astype(np.int16)  # 0.5 s, loud
    mic = RecordedMicrophone([Recording(Path("a.wav"), tone)], clock, out, gap_s=0.2, tail_s=1.0)
    out.start("hello there", 2)
    loud_while_playing = []
    while out.playing():
        loud_while_playing.append(is_speech(mic.read()))
    assert loud_while_playing and not any(loud_while_playing)  # the person waits
    chunks = []
    with pytest.raises(EOFError):
        for _ in range(1000):
            chunks.append(mic.read())
    loud = [is_speech(c) for c in chunks]
    first = loud.index(True)
    assert abs(first * 480 / 16000 - 0.2) < 0.05  # starts gap_s after the robot stopped
    assert sum(loud) == pytest.approx(8000 / 480, abs=2)


def test_a_missing_or_broken_answer_file_is_named(tmp_path: Path) -> None:
    from dialog.recorded import load_recordings

    with pytest.raises(InputError, match=r"nope\.wav"):
        load_recordings([tmp_path / "nope.wav"])
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF0000WAVEjunk")
    with pytest.raises(InputError, match=r"bad\.wav"):
        load_recordings([bad])


def test_the_microphone_opens_the_named_alsa_device(monkeypatch: pytest.MonkeyPatch) -> None:
    import dialog.speech as speech

    calls: list[list[str]] = []

    class _Proc:
        def __init__(self, argv: list[str], **_: object) -> None:
            import io

            calls.append(argv)
            self.stdout = io.BytesIO(bytes(960))

    monkeypatch.setattr(speech.shutil, "which", lambda name: "/usr/bin/" + name)
    monkeypatch.setattr(speech.subprocess, "Popen", _Proc)
    assert len(speech.Microphone(device="plughw:1").read()) == 960
    assert calls[0][:4] == ["arecord", "-q", "-D", "plughw:1"]
    speech.Microphone().read()
    assert "-D" not in calls[1]
