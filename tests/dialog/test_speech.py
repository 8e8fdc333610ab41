"""Speech: espeak-ng WAVs decoded by pocketsphinx with the grammar's JSGF (skip without espeak)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.recognizer import SAMPLE_RATE_HZ, SpeechRecognizer, read_wav, resample_to_16k
from dialog.session import DialogSession
from dialog.speech import Voice, espeak_available, synthesize

needs_espeak = pytest.mark.skipif(not espeak_available(), reason="espeak-ng is not installed")


def test_resampling_keeps_duration_and_dtype() -> None:
    x = (1000 * np.sin(np.linspace(0, 200, 22050))).astype(np.int16)
    y = resample_to_16k(x, 22050)
    assert y.dtype == np.int16 and abs(len(y) - SAMPLE_RATE_HZ) <= 1


def test_bad_wav_is_a_clear_error() -> None:
    from bus.errors import InputError

    with pytest.raises(InputError, match="not a readable PCM WAV"):
        read_wav(b"not a wav")


@pytest.fixture(scope="module")
def recognizer() -> SpeechRecognizer:
    return SpeechRecognizer()


@needs_espeak
@pytest.mark.slow
@pytest.mark.parametrize(
    "sentence",
    ["no there are three objects", "no the yellow one", "no next to each other", "yes"],
)
def test_decode_espeak_wav(recognizer: SpeechRecognizer, sentence: str) -> None:
    wav = synthesize(sentence, Voice("en-us", 150))
    assert recognizer.decode_wav(wav) == sentence.split()


@needs_espeak
@pytest.mark.slow
def test_spoken_answer_through_the_whole_chain(recognizer: SpeechRecognizer) -> None:
    s = DialogSession(speech=recognizer)
    for u in s.from_analysis(
        [
            DialogAct(
                ActKind.SCENE,
                objects=[ObjectRef(id=1, color="green"), ObjectRef(id=2, color="yellow")],
            ),
            DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
        ]
    ):
        s.delivered(u)
    pcm = read_wav(synthesize("no the yellow one", Voice("en-us", 150))).tobytes()
    chunks = [pcm[k : k + 3200] for k in range(0, len(pcm), 3200)]  # 100 ms each
    turn = s.hear_audio(chunks)
    assert turn.user is not None and turn.user.kind == ActKind.ASSERT_RESEGMENT
    assert turn.to_analysis[0].object == ObjectRef(id=2)


class _FakeOutput:
    """Plays 'forever' until stopped; reports how far it got."""

    def __init__(self) -> None:
        self.stopped = False
        self.started: list[str] = []

    def start(self, text: str, n_words: int) -> None:
        self.started.append(text)
        self.stopped = False

    def playing(self) -> bool:
        return not self.stopped

    def fraction_said(self) -> float:
        return 0.5

    def stop(self) -> None:
        self.stopped = True


class _FakeMic:
    """Silence, then the person's speech, then silence again (30 ms chunks)."""

    def __init__(self, speech_pcm: bytes, silence_chunks: int = 5) -> None:
        step = 960
        quiet = bytes(step)
        self.chunks = [quiet] * silence_chunks + [
            speech_pcm[k : k + step] for k in range(0, len(speech_pcm), step)
        ]

    def read(self) -> bytes:
        return self.chunks.pop(0) if self.chunks else bytes(960)


@needs_espeak
@pytest.mark.slow
def test_voice_barge_in_stops_playback_and_hears_the_person(
    recognizer: SpeechRecognizer,
) -> None:
    import io

    from dialog.runner import VoiceChannel

    s = DialogSession(speech=recognizer)
    (u,) = s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=[ObjectRef(id=1, color="green")]),
            DialogAct(ActKind.CHECK_SCENE),
        ]
    )
    pcm = read_wav(synthesize("yes", Voice("en-us", 150))).tobytes()
    out = _FakeOutput()
    ch = VoiceChannel(
        out,  # type: ignore[arg-type]
        _FakeMic(pcm),  # type: ignore[arg-type]
        recognizer,
        io.StringIO(),
        silence_end_s=0.3,
    )
    n = ch.say(u)
    assert out.stopped and n == len(u.words) // 2  # cut off mid-utterance
    s.delivered(u, n)
    turn = ch.listen(s, timeout_s=5.0)
    assert not isinstance(turn, type(None)) and turn.text == "yes"  # type: ignore[union-attr]


def test_espeak_phonemes_map_to_arpabet() -> None:
    from dialog.speech import espeak_to_arpabet

    assert espeak_to_arpabet("j'EloU") == ["Y", "EH", "L", "OW"]
    assert espeak_to_arpabet("'VD3") == ["AH", "DH", "ER"]
    assert espeak_to_arpabet("'VD3", rhotic=False) == ["AH", "DH", "AH"]
    assert espeak_to_arpabet("k3r'Ekt") == ["K", "ER", "EH", "K", "T"]


@pytest.mark.slow
@needs_espeak
def test_pronunciation_file_is_what_espeak_says() -> None:
    import re

    from dialog.grammar import DEFAULT_GRAMMAR
    from dialog.recognizer import PRONUNCIATIONS_FILE, read_dictionary
    from dialog.speech import espeak_pronunciations

    words = sorted(w for w in DEFAULT_GRAMMAR.vocabulary if re.fullmatch(r"[a-z']+", w))
    assert read_dictionary(PRONUNCIATIONS_FILE, words) == espeak_pronunciations(words)


def test_state_grammar_keeps_yes_no_and_only_the_expected_answers() -> None:
    from dialog.grammar import DEFAULT_GRAMMAR, SPEECH_EXCLUDED

    full = DEFAULT_GRAMMAR.to_jsgf(exclude=SPEECH_EXCLUDED)
    scene = DEFAULT_GRAMMAR.to_jsgf(exclude=SPEECH_EXCLUDED, kinds=("Count", "Explore"))
    assert "merge" in full and "merge" not in scene
    assert "there" in scene and "<feedback>" in scene and " yes " in scene
    assert "nope" not in full and "left most" not in full and "rightmost" in full


@needs_espeak
@pytest.mark.slow
def test_state_grammars_decode_the_expected_answers(recognizer: SpeechRecognizer) -> None:
    count = read_wav(synthesize("there are two objects", Voice("en-us", 150)))
    merge = read_wav(synthesize("merge them", Voice("en-us", 150)))
    try:
        recognizer.expect(ActKind.CHECK_SCENE)
        assert recognizer.decode(count) == ["there", "are", "two", "objects"]
        recognizer.expect(ActKind.REQUEST_MERGE)
        assert recognizer.decode(merge) == ["merge", "them"]
        recognizer.expect(None)  # the whole grammar
        assert recognizer.decode(merge) == ["merge", "them"]
    finally:
        recognizer.expect(None)


class _ExpectingRecognizer:
    """Records which answers the session tells the recogniser to expect."""

    def __init__(self) -> None:
        self.expected: list[object] = []

    def expect(self, act: object) -> None:
        self.expected.append(act)


def test_session_listens_for_the_answers_to_the_question_just_asked() -> None:
    from bus.acts import ActKind, DialogAct
    from dialog.session import DialogSession

    rec = _ExpectingRecognizer()
    session = DialogSession(speech=rec)  # type: ignore[arg-type]
    for act in (DialogAct(ActKind.CHECK_SCENE, nobjects=2), DialogAct(ActKind.REQUEST_HOLD)):
        for utt in session.say([act]):
            session.delivered(utt)
    assert rec.expected == [ActKind.CHECK_SCENE, None]


@pytest.mark.slow
def test_endpointing_feeds_the_speech_and_a_margin_of_quiet() -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    tone = (3000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)).astype(np.int16)
    audio = np.concatenate([np.zeros(rate // 2, np.int16), tone, np.zeros(rate, np.int16)])
    for chunk in (480, 1600, 7000):  # streaming chunk size must not matter
        rec = SpeechRecognizer(config=SpeechConfig(chunk_samples=chunk, endpoint_lead_s=-1.0))
        rec.decode(audio)
        assert rec.fed_s == pytest.approx(0.1 + 0.3 + 0.1, abs=0.011)  # the margin each side
    rec = SpeechRecognizer(config=SpeechConfig())
    rec.decode(audio)
    lead = rec.config.endpoint_lead_s
    assert rec.fed_s == pytest.approx(lead + 0.3 + 0.1, abs=0.011)  # the default lead before
    rec = SpeechRecognizer(config=SpeechConfig(endpointing=False))
    rec.decode(audio)
    assert rec.fed_s == pytest.approx(len(audio) / rate)


@pytest.mark.slow
def test_endpointing_lead_limits_the_quiet_before_the_words_only() -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    tone = (3000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)).astype(np.int16)
    audio = np.concatenate([np.zeros(rate // 2, np.int16), tone, np.zeros(rate, np.int16)])
    for lead in (0.0, 0.03):
        rec = SpeechRecognizer(config=SpeechConfig(endpoint_lead_s=lead))
        rec.decode(audio)
        assert rec.fed_s == pytest.approx(lead + 0.3 + 0.1, abs=0.011)  # the tail keeps 0.1 s


@pytest.mark.slow
@pytest.mark.parametrize("noise_rms", [300.0, 600.0])
def test_endpointing_trims_noise_louder_than_the_quiet_threshold(noise_rms: float) -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    rng = np.random.default_rng(1)
    tone = 6000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)
    clean = np.concatenate([np.zeros(rate // 2), tone, np.zeros(rate)])
    audio = np.round(clean + rng.normal(0.0, noise_rms, len(clean))).astype(np.int16)
    for chunk in (480, 1600, 7000):
        rec = SpeechRecognizer(
            config=SpeechConfig(chunk_samples=chunk, endpoint_snr=3.0, endpoint_lead_s=-1.0)
        )
        rec.decode(audio[: rate // 2])  # the microphone's floor before the person speaks
        rec.decode(audio)
        assert rec.fed_s == pytest.approx(0.1 + 0.3 + 0.1, abs=0.021)
    rec = SpeechRecognizer(config=SpeechConfig(endpoint_snr=0.0, endpoint_tail_snr=0.0))
    rec.decode(audio)
    assert rec.fed_s == pytest.approx(len(audio) / rate, abs=0.011)  # all "loud"


@pytest.mark.slow
def test_the_tail_threshold_trims_the_noise_after_the_words_not_before() -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    rng = np.random.default_rng(3)
    tone = 6000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)
    clean = np.concatenate([np.zeros(rate // 2), tone, np.zeros(rate)])
    audio = np.round(clean + rng.normal(0.0, 300.0, len(clean))).astype(np.int16)
    for chunk in (480, 1600, 7000):
        rec = SpeechRecognizer(config=SpeechConfig(chunk_samples=chunk, endpoint_tail_snr=3.0))
        rec.decode(audio[: rate // 2])  # the microphone's floor before the person speaks
        rec.decode(audio)
        # the noise before the words is "loud" (over endpoint_rms) and fed; after, 0.1 s
        assert rec.fed_s == pytest.approx(0.5 + 0.3 + 0.1, abs=0.021)
    rec = SpeechRecognizer(config=SpeechConfig(endpoint_tail_snr=0.0))
    rec.decode(audio[: rate // 2])
    rec.decode(audio)
    assert rec.fed_s == pytest.approx(len(audio) / rate, abs=0.011)  # off: all of it


@pytest.mark.slow
def test_noise_level_comes_from_earlier_input_when_an_utterance_starts_loud() -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    rng = np.random.default_rng(2)
    tone = 6000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)
    rec = SpeechRecognizer(config=SpeechConfig(endpoint_snr=3.0))
    quiet = np.round(rng.normal(0.0, 400.0, rate)).astype(np.int16)
    rec.decode(quiet)  # the microphone's floor before the person speaks
    words = np.concatenate([tone, np.zeros(rate // 2)])
    rec.decode(np.round(words + rng.normal(0.0, 400.0, len(words))).astype(np.int16))
    assert rec.fed_s == pytest.approx(0.3 + 0.1, abs=0.021)


@pytest.mark.slow
def test_a_first_utterance_that_starts_loud_keeps_its_start() -> None:
    from dialog.recognizer import SpeechConfig

    rate = SAMPLE_RATE_HZ
    # a weak onset (a fricative) then a loud vowel, with no input before it
    onset = 400 * np.sin(np.arange(int(0.15 * rate)) * 2.5)
    vowel = 8000 * np.sin(np.arange(int(0.3 * rate)) * 0.2)
    audio = np.concatenate([onset, vowel, np.zeros(rate)]).astype(np.int16)
    for chunk in (480, 1600):
        rec = SpeechRecognizer(config=SpeechConfig(chunk_samples=chunk, endpoint_snr=3.0))
        rec.decode(audio)
        assert rec.fed_s == pytest.approx(0.15 + 0.3 + 0.1, abs=0.011)


@needs_espeak
@pytest.mark.slow
@pytest.mark.parametrize(
    ("act", "sentence"),
    [
        (ActKind.REQUEST_RESEGMENT, "find out yourself"),  # ends in a weak fricative
        (ActKind.CHECK_SCENE, "that is correct"),  # a closure, then a burst
        (ActKind.CHECK_SCENE, "there are six objects"),
    ],
)
def test_endpointing_keeps_the_ends_of_words(
    recognizer: SpeechRecognizer, act: ActKind, sentence: str
) -> None:
    # 1.5 s of quiet after the words, as when the runner waits for the end of an answer
    speech = read_wav(synthesize(sentence, Voice("en-us", 150)))
    audio = np.concatenate([speech, np.zeros(3 * SAMPLE_RATE_HZ // 2, np.int16)])
    try:
        recognizer.expect(act)
        assert recognizer.decode(audio) == sentence.split()
        assert recognizer.fed_s < len(speech) / SAMPLE_RATE_HZ  # the quiet was not fed
    finally:
        recognizer.expect(None)


def test_speech_grammar_keeps_that_is_answers_but_not_that_for_the() -> None:
    import re

    from dialog.grammar import DEFAULT_GRAMMAR, SPEECH_EXCLUDED

    full = DEFAULT_GRAMMAR.to_jsgf(exclude=SPEECH_EXCLUDED)
    assert "| that is correct |" in full and "| that is right |" in full
    # "that" as a determiner or anaphora ("that one", "( the | that )") is left out
    assert not re.search(r"\bthat\b(?! is)(?!')", full)


def test_state_grammar_can_weight_the_unexpected_answers_in() -> None:
    from dialog.grammar import DEFAULT_GRAMMAR, SPEECH_EXCLUDED

    scene = DEFAULT_GRAMMAR.to_jsgf(
        exclude=SPEECH_EXCLUDED, kinds=("Count", "Explore"), others_weight=0.1
    )
    content = next(line for line in scene.splitlines() if line.startswith("<content>"))
    assert "/1/ there ( are" in content and "/0.1/ ( merge | join" in content
    assert "/0.1/ there" not in content  # an expected answer keeps its full weight


@needs_espeak
@pytest.mark.slow
def test_an_unexpected_answer_is_heard_with_weighted_state_grammars() -> None:
    from dialog.recognizer import SpeechConfig

    rec = SpeechRecognizer(config=SpeechConfig(unexpected_weight=0.1))
    merge = read_wav(synthesize("merge them", Voice("en-us", 150)))
    count = read_wav(synthesize("there are two objects", Voice("en-us", 150)))
    rec.expect(ActKind.REQUEST_MERGE)
    assert rec.decode(merge) == ["merge", "them"]  # expected
    assert rec.decode(count) == ["there", "are", "two", "objects"]  # unexpected
    rec.expect(ActKind.CHECK_SCENE)
    assert rec.decode(count) == ["there", "are", "two", "objects"]  # expected
    assert rec.decode(merge) == ["merge", "them"]  # unexpected


@needs_espeak
@pytest.mark.slow
@pytest.mark.parametrize("parallel", [True, False])
def test_the_chooser_hears_an_unexpected_answer_with_the_state_grammar_active(
    parallel: bool,
) -> None:
    from dialog.recognizer import SpeechConfig

    count = read_wav(synthesize("there are two objects", Voice("en-us", 150)))
    merge = read_wav(synthesize("merge them", Voice("en-us", 150)))
    plain = SpeechRecognizer()
    plain.expect(ActKind.REQUEST_MERGE)
    # the state grammar alone forces the count into an answer to the merge question
    assert plain.decode(count) != ["there", "are", "two", "objects"]
    rec = SpeechRecognizer(config=SpeechConfig(choose_full=True, choose_parallel=parallel))
    rec.expect(ActKind.REQUEST_MERGE)
    assert rec.decode(count) == ["there", "are", "two", "objects"]  # unexpected
    assert rec.decode(merge) == ["merge", "them"]  # expected
    rec.expect(ActKind.CHECK_SCENE)
    assert rec.decode(count) == ["there", "are", "two", "objects"]  # expected
    assert rec.decode(merge) == ["merge", "them"]  # unexpected


def _frequency_scaled(samples: np.ndarray, factor: float) -> np.ndarray:
    """The 16 kHz samples with every frequency multiplied by ``factor`` (and sped up)."""
    return resample_to_16k(samples, round(SAMPLE_RATE_HZ * factor))


@needs_espeak
@pytest.mark.slow
def test_the_warp_estimate_follows_the_voices_formants() -> None:
    from dialog.recognizer import SpeechConfig

    answers = [
        (ActKind.CHECK_SCENE, "there are two objects"),
        (ActKind.REQUEST_RESEGMENT, "no the yellow one"),
        (ActKind.REQUEST_MERGE, "merge them"),
    ]
    config = SpeechConfig(vtln=True, warp_utterances=3)
    warps: dict[float, float] = {}
    for factor in (1 / 1.1, 1.1):  # a longer and a shorter vocal tract than espeak's
        rec = SpeechRecognizer(config=config)
        assert rec.warp == 1.0
        for act, sentence in answers:
            rec.expect(act)
            rec.decode(
                _frequency_scaled(read_wav(synthesize(sentence, Voice("en-us", 150))), factor)
            )
        warps[factor] = rec.warp
        assert rec.warp in config.warp_grid
    # higher formants need filters that read higher frequencies: a larger inverse_linear factor
    assert warps[1.1] > warps[1 / 1.1]


@needs_espeak
@pytest.mark.slow
def test_without_vtln_the_front_end_is_not_warped(recognizer: SpeechRecognizer) -> None:
    recognizer.decode(read_wav(synthesize("yes", Voice("en-us+f3", 150))))
    assert recognizer.warp == 1.0


@needs_espeak
@pytest.mark.slow
def test_the_gated_chooser_decodes_the_whole_grammar_only_for_a_poor_fit() -> None:
    from dialog.recognizer import SpeechConfig

    count = read_wav(synthesize("there are two objects", Voice("en-us", 150)))
    merge = read_wav(synthesize("merge them", Voice("en-us", 150)))
    never = SpeechRecognizer(config=SpeechConfig(choose_full=True, choose_gate=-1e6))
    never.expect(ActKind.REQUEST_MERGE)
    # no state grammar result scores that badly: the count stays forced into the merge answers
    assert never.decode(count) != ["there", "are", "two", "objects"]
    rec = SpeechRecognizer(config=SpeechConfig(choose_full=True, choose_gate=-30.0))
    rec.expect(ActKind.REQUEST_MERGE)
    assert rec.decode(count) == ["there", "are", "two", "objects"]  # unexpected
    assert rec.decode(merge) == ["merge", "them"]  # expected


# --- per-speaker MLLR (dialog.adapt; skip without sphinxtrain) ---------------------------

needs_sphinxtrain = pytest.mark.skipif(
    bool(__import__("dialog.adapt", fromlist=["missing_tools"]).missing_tools()),
    reason="sphinxtrain / sphinxbase-utils / pocketsphinx (Debian) are not installed",
)


def _model_dir() -> Path:
    from pocketsphinx import get_model_path

    return Path(get_model_path()) / "en-us" / "en-us"


def test_the_quantised_mixture_weights_read_as_probabilities() -> None:
    from dialog.adapt import read_sendump

    w = read_sendump(_model_dir() / "sendump")
    assert w.shape == (5126, 3, 128)  # senones × streams × Gaussians of the en-us model
    assert np.allclose(w.sum(axis=2), 1.0)
    # a senone's weight is spread over a few of its codebook's Gaussians, not uniform
    assert float(np.median(w.max(axis=2))) > 5.0 / 128


def test_a_transform_is_shrunk_towards_the_identity(tmp_path: Path) -> None:
    from bus.errors import DeviceError
    from dialog.adapt import shrink_mllr

    a = np.array([[2.0, 1.0], [0.0, 3.0]])
    rows = [" ".join(f"{v:g}" for v in r) for r in a]
    text = "\n".join(["1", "1", "2", *rows, "4 -2", "1.0 1.0"]) + "\n"
    path = tmp_path / "mllr"
    path.write_text(text)
    shrink_mllr(path, 0.25)
    v = [float(x) for x in path.read_text().split()]
    assert v[:3] == [1, 1, 2]
    assert np.allclose(np.array(v[3:7]).reshape(2, 2), [[1.25, 0.25], [0.0, 1.5]])
    assert np.allclose(v[7:9], [1.0, -0.5]) and v[9:] == [1.0, 1.0]
    path.write_text("1\n1\n2\n1 0\n")
    with pytest.raises(DeviceError, match="not an MLLR file"):
        shrink_mllr(path, 0.5)


def _align_score(pcm: bytes, words: list[str], mllr: Path | None) -> int:
    from pocketsphinx import Decoder

    extra = {"mllr": str(mllr)} if mllr is not None else {}
    d = Decoder(lm=None, logfn="/dev/null", **extra)
    d.set_align_text(" ".join(words))
    d.start_utt()
    d.process_raw(pcm, False, True)
    d.end_utt()
    h = d.hyp()
    assert h is not None
    return int(d.get_logmath().log(h.best_score))


@needs_espeak
@needs_sphinxtrain
@pytest.mark.slow
def test_the_speakers_transform_makes_their_speech_more_likely() -> None:
    from pocketsphinx import get_model_path

    from dialog.adapt import MllrAdapter

    sentences = ["no there are three objects", "split the red one", "they are one object"]
    rng = np.random.default_rng(0)
    utts: list[tuple[bytes, list[str]]] = []
    for s in sentences:
        x = read_wav(synthesize(s, Voice("en-029", 160, pitch=45))).astype(np.float64)
        x += rng.normal(0.0, 50.0, len(x))  # the recogniser's noise floor
        utts.append((np.clip(x, -32768, 32767).astype("<i2").tobytes(), s.split()))
    dictionary = Path(get_model_path()) / "en-us" / "cmudict-en-us.dict"
    adapter = MllrAdapter(_model_dir(), dictionary)
    try:
        assert adapter.poll() is None and not adapter.running
        adapter.start(utts)
        assert adapter.running
        path = adapter.poll(wait=True)
        assert path is not None and adapter.last_wall_s > 0
        assert adapter.poll() is None  # collected once
        lines = path.read_text().split("\n")
        assert lines[:3] == ["1", "3", "13"]  # one class, three streams of 13
        before = sum(_align_score(p, w, None) for p, w in utts)
        after = sum(_align_score(p, w, path) for p, w in utts)
        assert after > before
    finally:
        adapter.close()


@needs_espeak
@needs_sphinxtrain
@pytest.mark.slow
def test_the_recogniser_adapts_to_a_speaker_and_starts_again_for_the_next() -> None:
    from dialog.recognizer import SpeechConfig

    rec = SpeechRecognizer(config=SpeechConfig(mllr=True, mllr_utterances=2, mllr_weight=0.5))
    voice = Voice("en-us", 150)
    rec.expect(ActKind.CHECK_SCENE)
    assert rec.decode_wav(synthesize("no there are three objects", voice))
    assert rec.mllr_path is None
    assert rec.decode_wav(synthesize("there are two objects", voice))
    assert rec.mllr_path is None  # estimated in a child process while the robot talks
    words = rec.decode_wav(synthesize("there are four objects", voice))
    assert rec.mllr_path is not None and rec.mllr_adapt_s > 0
    assert words == ["there", "are", "four", "objects"]
    # a jump of the cepstral mean (here a 6 times louder input: another microphone or
    # speaker) goes back to the speaker-independent model
    x = read_wav(synthesize("no there are three objects", Voice("en-us+f3", 150)))
    rec.decode(np.clip(6.0 * x, -32768, 32767).astype(np.int16))
    assert rec.mllr_path is None


@pytest.mark.slow
def test_without_the_tools_adaptation_is_off_with_a_clear_message(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    import dialog.adapt
    from bus.errors import DeviceError
    from dialog.recognizer import SpeechConfig

    monkeypatch.setattr(dialog.adapt, "find_tool", lambda name: None)
    with pytest.raises(DeviceError, match="sphinxtrain"):
        dialog.adapt.MllrAdapter(_model_dir(), Path("/nonexistent"))
    with caplog.at_level("WARNING"):
        rec = SpeechRecognizer(config=SpeechConfig(mllr=True))
    assert "no speaker adaptation" in caplog.text and rec.mllr_adapt_s == 0.0


@needs_espeak
@needs_sphinxtrain
@pytest.mark.slow
def test_enrolment_adapts_to_the_prompts_read_and_keeps_the_transform() -> None:
    from dialog.recognizer import SpeechConfig

    rec = SpeechRecognizer(config=SpeechConfig(mllr=True))
    voice = Voice("en-029", 160, pitch=45)
    prompts = ["the orange box is on top of the green one", "no there are eight pieces"]
    assert rec.enrol([(read_wav(synthesize(p, voice)), p.split()) for p in prompts])
    path = rec.mllr_path
    assert path is not None and rec.mllr_adapt_s > 0
    rec.expect(ActKind.REQUEST_RESEGMENT)
    x = read_wav(synthesize("the green one", voice))
    assert rec.decode(x) == ["the", "green", "one"]
    rec.decode(np.clip(6.0 * x, -32768, 32767).astype(np.int16))  # a jump of the mean
    assert rec.mllr_path == path  # the enrolled speaker's transform stays


@needs_espeak
@pytest.mark.slow
def test_a_best_path_ending_inside_a_phrase_gives_way_to_a_whole_sentence() -> None:
    from dialog.recognizer import SpeechConfig

    audio = read_wav(synthesize("merge them", Voice("en-us", 150)))
    loud = np.flatnonzero(np.abs(audio.astype(np.int32)) > 300)
    # the last word's end clipped: the best path stops inside "merge them"
    cut = audio[: int(loud[0] + 0.9 * (loud[-1] - loud[0]))]
    heard = {}
    for n in (0, 50):
        rec = SpeechRecognizer(config=SpeechConfig(complete_nbest=n))
        rec.expect(ActKind.REQUEST_MERGE)
        words = rec.decode(cut)
        heard[n] = (words, rec.is_sentence(words))
    assert heard[0][1] is False  # without: a partial path ("merge the")
    assert heard[50] == (["merge", "them"], True)


@needs_espeak
@pytest.mark.slow
def test_a_weighted_yes_no_prefix_keeps_every_shape_of_answer() -> None:
    from dialog.grammar import DEFAULT_GRAMMAR
    from dialog.recognizer import SpeechConfig

    plain = DEFAULT_GRAMMAR.to_jsgf()
    assert "[ <feedback> ] <content>" in plain
    weighted = DEFAULT_GRAMMAR.to_jsgf(prefix_weight=0.3)
    assert "/1/ <feedback> | /0.3/ <feedback> <content> | /1/ <content>" in weighted
    rec = SpeechRecognizer(config=SpeechConfig(prefix_weight=0.3))
    assert "/0.3/ <feedback> <content>" in rec.jsgf
    # the weighted grammar still holds the three shapes of answer, and no partial one
    for words in ("no", "no the yellow one", "the yellow one"):
        assert rec.is_sentence(words.split())
    assert not rec.is_sentence(["no", "the", "one", "at"])
    assert rec.decode(read_wav(synthesize("no the yellow one", Voice("en-us", 150)))) == [
        "no",
        "the",
        "yellow",
        "one",
    ]


@needs_espeak
@pytest.mark.slow
def test_the_cpu_time_of_a_decode_is_counted_once_by_stage() -> None:
    import time

    from dialog.recognizer import CPU_STAGES, SpeechConfig

    audio = read_wav(synthesize("merge them", Voice("en-us", 150)))
    rec = SpeechRecognizer(config=SpeechConfig(cmn_redecode=0.0, vtln=False))
    rec.expect(ActKind.REQUEST_MERGE)
    t = time.process_time()
    rec.decode(audio)
    spent = time.process_time() - t
    assert set(rec.cpu_s) == set(CPU_STAGES)
    assert rec.cpu_s["search"] > 0 and rec.cpu_s["final hypothesis"] > 0
    # no jump of the mean looked for, no warp: nothing decoded twice
    assert rec.cpu_s["second decode"] == 0 and rec.cpu_s["warp estimate"] == 0
    # the front end runs inside the search's method: its time is not counted there too
    assert sum(rec.cpu_s.values()) <= spent + 1e-3


def test_a_timed_stage_inside_another_is_counted_in_its_own_stage_only() -> None:
    import time

    from dialog.recognizer import _stage

    def busy(s: float) -> None:
        t = time.process_time()
        while time.process_time() - t < s:
            pass

    class Timed(SpeechRecognizer):
        def __init__(self) -> None:  # no decoder: only the accounting
            self.cpu_s = {"outer": 0.0, "inner": 0.0}
            self._nested_s = 0.0

        @_stage("inner")
        def inner(self) -> None:
            busy(0.03)

        @_stage("outer")
        def outer(self) -> None:
            busy(0.02)
            self.inner()
            self.inner()

    rec = Timed()
    rec.outer()
    assert 0.06 <= rec.cpu_s["inner"] < 0.08
    assert 0.02 <= rec.cpu_s["outer"] < 0.04  # without the inner 0.06
