"""Dialog benchmarks: interpreter latency per word, typed utterance → robot response, speech.

    .venv/bin/python bench/bench_dialog.py            # latency figures
    .venv/bin/python bench/bench_dialog.py --speech   # + espeak-ng → pocketsphinx accuracy, RTF
    .venv/bin/python bench/bench_dialog.py --speech-only [--sets tuning,held-out]
        [--no-state] [--no-espeak-dict] [--no-exclude] [--exclude-that-is] [--no-endpoint]
        [--no-cmn-redecode] [--unexpected-weight W] [--noise-floor RMS] [--wip W]
        [--choose-full [--choose-margin M] [--choose-redecode] [--choose-gate S]]
        [--no-filler] [--topn N] [--complete-nbest N] [--lw W]
        [--ds N] [--batch-cmn] [--vtln [--warp-utterances K] [--warp-grid W,W,…]] [--warp W]
        [--mllr [--mllr-utterances N] [--mllr-min-score S] [--mllr-shift-only]
         [--mllr-weight W] [--mllr-max-utterances M]
         [--mllr-enrol]]
        [--endpoint-snr R] [--endpoint-tail-snr R] [--[no-]minimise-grammar]
        [--beam B] [--pbeam B] [--wbeam B] [--silprob P]
        # speech only, with ablations; sets: tuning, held-out, new-held-out, unexpected,
        # adapt-dev, fresh-voices, blind-noisy, blind-clean, tuning-noisy, adapt-dev-noisy

Prints medians. The speech part synthesises the domain sentences with several espeak-ng voices
and speeds, resamples to 16 kHz and decodes them in JSGF grammar mode against the grammar of
the answers expected after the robot act each sentence answers; for a tuning set and a
held-out set (other sentences, other voices) it reports sentence
accuracy (exact words), meaning accuracy (same interpretation as the typed sentence) and the
real-time factor (decode time / audio duration; wall clock, and the process's CPU time, which
other jobs on a shared machine disturb less).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.adapt import ENROL_PROMPTS
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.recognizer import SpeechConfig
from dialog.session import DialogSession
from dialog.speech import Voice

UTTERANCES = [
    "no there are three objects",
    "no, the yellow one!",
    "uh, no, next to each other",
    "yes",
    "the green, I mean the yellow one",
    "well um split the red one into three pieces",
    "no, the leftmost green one should be split",
    "they are one object",
    "two, uh, three objects",
    "on top, no, next to each other",
]

# (robot act the sentence answers, sentence). TUNE was used while choosing the recogniser's
# settings; HELD_OUT (other sentences, other voices) was not.
TUNE_SENTENCES = [
    (ActKind.CHECK_SCENE, "no there are three objects"),
    (ActKind.CHECK_SCENE, "there are two objects"),
    (ActKind.REQUEST_RESEGMENT, "no the yellow one"),
    (ActKind.REQUEST_RESEGMENT, "the green one"),
    (ActKind.REQUEST_RESEGMENT, "no next to each other"),
    (ActKind.CHECK_SCENE, "yes"),
    (ActKind.CHECK_SCENE, "no"),
    (ActKind.REQUEST_RESEGMENT, "on top of each other"),
    (ActKind.REQUEST_RESEGMENT, "one behind the other"),
    (ActKind.REQUEST_RESEGMENT, "split the red one"),
    (ActKind.REQUEST_RESEGMENT, "the left one"),
    (ActKind.REQUEST_RESEGMENT, "the one on the right"),
    (ActKind.REQUEST_RESEGMENT, "yes they are next to each other"),
    (ActKind.REQUEST_RESEGMENT, "no the blue segment"),
    (ActKind.REQUEST_MERGE, "they are one object"),
    (ActKind.REQUEST_MERGE, "merge them"),
    (ActKind.REQUEST_RESEGMENT, "find out yourself"),
    (ActKind.CHECK_SCENE, "that is correct"),
    (ActKind.REQUEST_RESEGMENT, "split it into three"),
    (ActKind.CHECK_SCENE, "there are four objects"),
]
HELD_OUT_SENTENCES = [
    (ActKind.CHECK_SCENE, "no there are five objects"),
    (ActKind.CHECK_SCENE, "there is one object"),
    (ActKind.CHECK_SCENE, "three objects"),
    (ActKind.CHECK_SCENE, "yes there are three"),
    (ActKind.CHECK_SCENE, "no there are two objects"),
    (ActKind.CHECK_SCENE, "i do not know"),
    (ActKind.REQUEST_RESEGMENT, "the orange one"),
    (ActKind.REQUEST_RESEGMENT, "no the purple one"),
    (ActKind.REQUEST_RESEGMENT, "the rightmost one"),
    (ActKind.REQUEST_RESEGMENT, "no they are side by side"),
    (ActKind.REQUEST_RESEGMENT, "in front of each other"),
    (ActKind.REQUEST_RESEGMENT, "split the white box"),
    (ActKind.REQUEST_RESEGMENT, "the biggest one"),
    (ActKind.REQUEST_RESEGMENT, "yes"),
    (ActKind.REQUEST_RESEGMENT, "no the green segment"),
    (ActKind.REQUEST_RESEGMENT, "the one on the left"),
    (ActKind.REQUEST_RESEGMENT, "split it into two"),
    (ActKind.REQUEST_RESEGMENT, "no on top of each other"),
    (ActKind.REQUEST_MERGE, "yes merge them"),
    (ActKind.REQUEST_MERGE, "no"),
    (ActKind.REQUEST_MERGE, "they belong together"),
    (ActKind.REQUEST_MERGE, "no they are next to each other"),
    (ActKind.CHECK_SCENE, "there are six objects"),
    (ActKind.REQUEST_RESEGMENT, "the black one"),
]
# A second held-out set, written after the errors of HELD_OUT had been looked at (so HELD_OUT
# no longer is one for the changes made after that): other sentences, some of them answers
# the robot's act does not expect (a count after a merge question, a merge after a scene
# check), other voices, speeds and pitches. Nothing was tuned on it.
NEW_HELD_OUT_SENTENCES = [
    (ActKind.CHECK_SCENE, "that is right"),
    (ActKind.CHECK_SCENE, "there should be three objects"),
    (ActKind.CHECK_SCENE, "no there are two"),
    (ActKind.CHECK_SCENE, "correct"),
    (ActKind.CHECK_SCENE, "not quite there are five objects"),
    (ActKind.CHECK_SCENE, "four objects"),
    (ActKind.CHECK_SCENE, "no they are three objects"),
    (ActKind.CHECK_SCENE, "i am not sure"),
    (ActKind.CHECK_SCENE, "no merge the two red ones"),
    (ActKind.REQUEST_RESEGMENT, "the brown one"),
    (ActKind.REQUEST_RESEGMENT, "no the small one"),
    (ActKind.REQUEST_RESEGMENT, "no one in front of the other"),
    (ActKind.REQUEST_RESEGMENT, "they are stacked"),
    (ActKind.REQUEST_RESEGMENT, "the pink object"),
    (ActKind.REQUEST_RESEGMENT, "split the blue one into two pieces"),
    (ActKind.REQUEST_RESEGMENT, "no they are beside each other"),
    (ActKind.REQUEST_RESEGMENT, "the middle one"),
    (ActKind.REQUEST_RESEGMENT, "the thing on the right"),
    (ActKind.REQUEST_RESEGMENT, "push it"),
    (ActKind.REQUEST_RESEGMENT, "there are three objects"),
    (ActKind.REQUEST_MERGE, "yes they are one object"),
    (ActKind.REQUEST_MERGE, "join them"),
    (ActKind.REQUEST_MERGE, "they go together"),
    (ActKind.REQUEST_MERGE, "no they are on top of each other"),
    (ActKind.REQUEST_MERGE, "no they are two objects"),
]
# Tuning sentences answered after a robot act that does not expect them (the tuning voices):
# for choosing the margin of the whole-grammar chooser (--choose-full).
UNEXPECTED_SENTENCES = [
    (ActKind.REQUEST_MERGE, "there are two objects"),
    (ActKind.REQUEST_RESEGMENT, "there are four objects"),
    (ActKind.CHECK_SCENE, "merge them"),
    (ActKind.CHECK_SCENE, "the green one"),
    (ActKind.CHECK_SCENE, "no next to each other"),
    (ActKind.REQUEST_MERGE, "split the red one"),
    (ActKind.CHECK_SCENE, "split it into three"),
]
TUNE_VOICES = [
    Voice("en-us", 140),
    Voice("en-us", 175),
    Voice("en-gb", 150),
    Voice("en-us+f3", 150),
]
HELD_OUT_VOICES = [
    Voice("en-us+m3", 160),
    Voice("en-gb-x-rp", 170),
    Voice("en-us+f2", 135),
    Voice("en-us", 195),
]
NEW_HELD_OUT_VOICES = [
    Voice("en-us+m1", 150, pitch=40),
    Voice("en-gb-scotland", 165, pitch=55),
    Voice("en-us+f4", 145, pitch=65),
    Voice("en-us-nyc", 180, pitch=45),
]
# The tuning sentences in voices of no other set, accents and pitches far from the tuning
# voices: for developing speaker adaptation (--mllr) without looking at the held-out sets.
ADAPT_DEV_VOICES = [
    Voice("en-029", 160, pitch=45),
    Voice("en-gb-x-gbcwmd", 155, pitch=60),
    Voice("en-us+m7", 170, pitch=35),
    Voice("en-gb-x-gbclan+f1", 150, pitch=70),
]
# The held-out sentences in voices no set had used before (added 2026-12-25 to choose between
# two settings whose held-out figures had both been seen): validation only.
FRESH_VOICES = [
    Voice("en-gb+m2", 155, pitch=50),
    Voice("en-us+f1", 160, pitch=55),
    Voice("en-gb-x-rp+f3", 145, pitch=45),
    Voice("en-us+m5", 185, pitch=40),
]
# Voices no set had used (added 2026-12-25, h-speech9), for the final validation of issue 33
# item 5 on the blind held-out sentences (BLIND_HELD_SENTENCES) with noise (NOISY_SETS).
BLIND_VOICES = [
    Voice("en-us+m6", 150, pitch=42),
    Voice("en-gb+f5", 165, pitch=62),
    Voice("en-gb-x-gbclan+m4", 145, pitch=38),
    Voice("en-us-nyc+f2", 175, pitch=58),
]
# Sets heard through a noisy channel: (SNR in dB of white noise against the speech's RMS,
# seconds of that noise before and after the words, as a microphone records them).
NOISY_SETS: dict[str, tuple[float, float]] = {"blind-noisy": (30.0, 0.3)}
BLIND_SENTENCES_PER_SET = 30


def blind_held_sentences() -> list[tuple[ActKind, str]]:
    """The held-out half of the third blind paraphrase set (tests/dialog), those whose words
    are a whole sentence of the speech grammar the robot's question listens with (the
    recogniser can say no other), every k-th of them up to BLIND_SENTENCES_PER_SET."""
    from dialog.recognizer import SpeechRecognizer

    here = Path(__file__).resolve().parents[1] / "tests" / "dialog"
    sys.path.insert(0, str(here))
    from blind_paraphrases_3 import split
    from dialog_paraphrases import CONTEXTS

    rec = SpeechRecognizer()
    fit: list[tuple[ActKind, str]] = []
    for context, utterance, _ in split()[1]:
        act = CONTEXTS[context].kind
        words = tokenize(utterance)
        rec.expect(act)
        if words and rec.is_sentence(words) and (act, " ".join(words)) not in fit:
            fit.append((act, " ".join(words)))
    step = max(1, len(fit) // BLIND_SENTENCES_PER_SET)
    return fit[::step][:BLIND_SENTENCES_PER_SET]


def noisy(samples: np.ndarray, snr_db: float, pad_s: float, key: str) -> np.ndarray:
    """``samples`` (int16, 16 kHz) with ``pad_s`` of quiet on each side and white Gaussian
    noise at ``snr_db`` below the RMS of the speech's loud frames (those over a tenth of the
    loudest); the noise is drawn from a generator keyed by ``key`` (the sentence and voice)."""
    import zlib

    x = np.asarray(samples, dtype=np.float64)
    frames = x[: len(x) // 160 * 160].reshape(-1, 160)
    rms = np.sqrt((frames**2).mean(axis=1))
    speech_rms = float(np.sqrt(np.mean(rms[rms > 0.1 * rms.max()] ** 2)))
    pad = np.zeros(round(pad_s * 16000))
    x = np.concatenate([pad, x, pad])
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    x += rng.normal(0.0, speech_rms / 10 ** (snr_db / 20), len(x))
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)


SPEECH_SETS: dict[str, tuple[list[tuple[ActKind, str]], list[Voice]]] = {
    "tuning": (TUNE_SENTENCES, TUNE_VOICES),
    "held-out": (HELD_OUT_SENTENCES, HELD_OUT_VOICES),
    "new-held-out": (NEW_HELD_OUT_SENTENCES, NEW_HELD_OUT_VOICES),
    "unexpected": (UNEXPECTED_SENTENCES, TUNE_VOICES),
    "adapt-dev": (TUNE_SENTENCES, ADAPT_DEV_VOICES),
    "fresh-voices": (HELD_OUT_SENTENCES, FRESH_VOICES),
    "blind-noisy": ([], BLIND_VOICES),  # sentences: blind_held_sentences()
    "blind-clean": ([], BLIND_VOICES),  # the same without the noisy channel
    # the tuning sentences and voices through the same channel: for development
    "tuning-noisy": (TUNE_SENTENCES, TUNE_VOICES),
    "adapt-dev-noisy": (TUNE_SENTENCES, ADAPT_DEV_VOICES),
}
NOISY_SETS.update({"tuning-noisy": (30.0, 0.3), "adapt-dev-noisy": (30.0, 0.3)})


def bench_interpreter(repeats: int) -> None:
    interp = Interpreter()
    per_word: list[float] = []
    for _ in range(repeats):
        for u in UTTERANCES:
            words = tokenize(u)
            # incremental: re-interpret at every word, as the interpreter module does
            for k in range(1, len(words) + 1):
                t = time.perf_counter()
                interp.interpret(words[:k])
                per_word.append(time.perf_counter() - t)
    print(
        f"interpreter latency per word (incremental re-parse): median "
        f"{1e3 * statistics.median(per_word):.2f} ms, p90 "
        f"{1e3 * sorted(per_word)[int(0.9 * len(per_word))]:.2f} ms over {len(per_word)}"
    )


def bench_response(repeats: int) -> None:
    times: list[float] = []
    scene = [
        ObjectRef(id=1, color="green", place="leftmost"),
        ObjectRef(id=2, color="yellow", place="rightmost"),
    ]
    for _ in range(repeats):
        s = DialogSession()
        for u in s.from_analysis(
            [
                DialogAct(ActKind.SCENE, objects=scene),
                DialogAct(
                    ActKind.REQUEST_RESEGMENT,
                    object=ObjectRef(id=1),
                    nobjects=2,
                    relation=Relation.TOP_OF,
                ),
            ]
        ):
            s.delivered(u)
        for text in ("No, the yellow one!", "uh, no, next to each other", "blah blah"):
            t = time.perf_counter()
            turn = s.hear_text(text)
            # the robot's response: the act for the analysis, or the words to say
            if not turn.to_analysis:
                _ = [u.text for u in turn.utterances]
            times.append(time.perf_counter() - t)
    print(
        f"typed utterance → robot response: median {1e3 * statistics.median(times):.2f} ms "
        f"over {len(times)}"
    )


# The speech grammar's exclusions before "that is …" answers were kept (only the alternatives
# "that", "that one" … beside "the" are left out now): --exclude-that-is, for the ablation.
EXCLUDE_THAT_IS = (
    "that is",
    "that is correct",
    "that is right",
    "that is true",
    "this is correct",
    "that is it",
    "that is fine",
    "that is wrong",
    "that is not right",
    "that is not correct",
)


def bench_speech(config: SpeechConfig, sets: list[str], enrol: bool = False) -> None:
    from dialog.recognizer import SAMPLE_RATE_HZ, SpeechRecognizer, read_wav
    from dialog.speech import espeak_available, synthesize

    if not espeak_available():
        print("speech: espeak-ng not installed, skipped")
        return
    interp = Interpreter()
    for set_name in sets:
        sentences, voices = SPEECH_SETS[set_name]
        if set_name in ("blind-noisy", "blind-clean"):
            sentences = blind_held_sentences()
        channel = NOISY_SETS.get(set_name)
        # a recogniser of its own per set: the live cepstral mean carries over from one
        # utterance to the next, so a set's figure would depend on the sets run before it
        rec = SpeechRecognizer(config=config)
        exact = meaning = n = 0
        rtfs: list[float] = []
        cpu_rtfs: list[float] = []
        audio_s = cpu_s = child_s = 0.0
        enrol_s: list[float] = []
        estimates = 0
        misses: list[str] = []
        per_voice: list[str] = []
        for voice in voices:
            voice_exact = exact
            label = f"{voice.name}@{voice.speed_wpm}" + (
                f"/p{voice.pitch}" if voice.pitch != Voice.pitch else ""
            )
            if enrol:
                t = time.perf_counter()
                enrolled = rec.enrol(
                    [(read_wav(synthesize(p, voice)), tokenize(p)) for p in ENROL_PROMPTS]
                )
                enrol_s.append(time.perf_counter() - t)
                if not enrolled:
                    print(f"  {label}: enrolment failed")
            for act, s in sentences:
                audio = read_wav(synthesize(s, voice))
                if channel is not None:
                    audio = noisy(audio, *channel, key=f"{s}|{label}")
                rec.expect(act)
                load_s = rec.mllr_load_s
                adapt_s = rec.mllr_adapt_s
                children = os.times()
                t = time.perf_counter()
                c = time.process_time()
                words = rec.decode(audio)
                cpu = time.process_time() - c
                wall = time.perf_counter() - t
                after = os.times()
                # per utterance: the decode alone; speaker adaptation (the estimate in child
                # processes, waited for at the next utterance's start, and loading the
                # adapted model) goes into the totals below
                adapt_wall = rec.mllr_adapt_s - adapt_s
                estimates += adapt_wall > 0
                load = rec.mllr_load_s - load_s
                duration_s = len(audio) / SAMPLE_RATE_HZ
                rtfs.append((wall - adapt_wall) / duration_s)
                cpu_rtfs.append((cpu - load) / duration_s)
                audio_s += duration_s
                cpu_s += cpu
                child_s += (after.children_user + after.children_system) - (
                    children.children_user + children.children_system
                )
                n += 1
                want = tokenize(s)
                exact += words == want
                same = interp.interpret(words).concepts == interp.interpret(want).concepts
                meaning += same
                if words != want:
                    misses.append(
                        f"  {label}: {s!r} → {' '.join(words)!r}{' (same meaning)' if same else ''}"
                    )
            extra = f" warp {rec.warp:g}" if config.vtln else ""
            extra += f" mllr {'yes' if rec.mllr_path else 'no'}" if config.mllr else ""
            per_voice.append(f"{label} {exact - voice_exact}/{len(sentences)}{extra}")
        heard = f", noise {channel[0]:g} dB SNR, {channel[1]:g} s each side" if channel else ""
        print(
            f"speech, {set_name} ({len(voices)} voices/speeds × {len(sentences)} sentences"
            f"{heard}): "
            f"sentence accuracy {100 * exact / n:.1f} %, meaning accuracy "
            f"{100 * meaning / n:.1f} %, real-time factor median {statistics.median(rtfs):.3f}"
            f" (CPU {statistics.median(cpu_rtfs):.3f}, mean {statistics.mean(cpu_rtfs):.3f}, "
            f"max {max(cpu_rtfs):.3f})"
        )
        if enrol_s:
            print(
                f"  enrolment ({len(ENROL_PROMPTS)} prompts, decoded and estimated): wall "
                f"{statistics.mean(enrol_s):.2f} s per voice (not in the figures above)"
            )
        elif config.mllr:
            print(
                f"  speaker adaptation: {estimates} estimates, wall {rec.mllr_adapt_s:.2f} s "
                f"in all ({rec.mllr_adapt_s / max(estimates, 1):.2f} s each, of which "
                f"loading {rec.mllr_load_s / max(estimates, 1):.2f} s); CPU RTF over the "
                f"set {cpu_s / audio_s:.3f} without the child processes, "
                f"{(cpu_s + child_s) / audio_s:.3f} with them"
            )
        stages = ", ".join(f"{k} {v / audio_s:.3f}" for k, v in rec.cpu_s.items())
        rest = (cpu_s - sum(rec.cpu_s.values())) / audio_s
        print(f"  CPU seconds per second of audio, by stage: {stages}, the rest {rest:.3f}")
        print("  per voice: " + ", ".join(per_voice))
        for m in misses:
            print(m)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--speech", action="store_true", help="also run the speech benchmark")
    ap.add_argument("--speech-only", action="store_true", help="only the speech benchmark")
    ap.add_argument("--no-state", action="store_true", help="speech: whole grammar only")
    ap.add_argument("--no-espeak-dict", action="store_true", help="speech: CMU dictionary only")
    ap.add_argument("--no-exclude", action="store_true", help="speech: keep every wording")
    ap.add_argument(
        "--exclude-that-is",
        action="store_true",
        help='speech: also leave out the "that is …" answers (the exclusions before)',
    )
    ap.add_argument(
        "--no-endpoint", action="store_true", help="speech: feed the quiet around speech too"
    )
    ap.add_argument(
        "--no-cmn-redecode", action="store_true", help="speech: no second pass on a CMN jump"
    )
    ap.add_argument(
        "--sets",
        default="tuning,held-out",
        help=f"speech: comma-separated sets out of {','.join(SPEECH_SETS)}",
    )
    ap.add_argument(
        "--unexpected-weight",
        type=float,
        default=SpeechConfig.unexpected_weight,
        help="speech: weight of the unexpected answers in a state grammar (0: left out)",
    )
    ap.add_argument(
        "--choose-full",
        action="store_true",
        help="speech: decode with the whole grammar too, keep it when it scores better",
    )
    ap.add_argument(
        "--choose-margin",
        type=float,
        default=SpeechConfig.choose_margin,
        help="speech: how much better the whole grammar's path score must be",
    )
    ap.add_argument(
        "--choose-redecode",
        action="store_true",
        help="speech: the chooser decodes the buffered audio again (no second decoder)",
    )
    ap.add_argument(
        "--choose-gate",
        type=float,
        default=SpeechConfig.choose_gate,
        help="speech: the chooser only below this path score per frame (< 0; no second decoder)",
    )
    ap.add_argument("--no-filler", action="store_true", help="speech: fsgusefiller=no")
    ap.add_argument("--topn", type=int, default=SpeechConfig.topn)
    ap.add_argument(
        "--complete-nbest",
        type=int,
        default=SpeechConfig.complete_nbest,
        help="speech: N-best entries searched for a whole sentence when the best path is not one",
    )
    ap.add_argument("--ds", type=int, default=SpeechConfig.ds, help="speech: frame downsampling")
    ap.add_argument(
        "--batch-cmn",
        action="store_true",
        help="speech: on a cepstral-mean jump, decode again with the utterance's own mean",
    )
    ap.add_argument(
        "--vtln", action="store_true", help="speech: estimate a warp factor per speaker"
    )
    ap.add_argument(
        "--warp-utterances",
        type=int,
        default=SpeechConfig.warp_utterances,
        help="speech: utterances of a speaker the warp estimate sums over",
    )
    ap.add_argument(
        "--warp-grid",
        default=",".join(f"{w:g}" for w in SpeechConfig.warp_grid),
        help="speech: comma-separated warp factors the estimate tries",
    )
    ap.add_argument(
        "--warp", type=float, default=SpeechConfig.warp, help="speech: (initial) warp factor"
    )
    ap.add_argument(
        "--mllr", action="store_true", help="speech: unsupervised MLLR per speaker (sphinxtrain)"
    )
    ap.add_argument(
        "--mllr-utterances",
        type=int,
        default=SpeechConfig.mllr_utterances,
        help="speech: utterances of a speaker the MLLR transform is estimated from",
    )
    ap.add_argument(
        "--mllr-min-score",
        type=float,
        default=SpeechConfig.mllr_min_score,
        help="speech: path score per frame an utterance needs to be used for MLLR",
    )
    ap.add_argument("--mllr-weight", type=float, default=SpeechConfig.mllr_weight)
    ap.add_argument("--mllr-max-utterances", type=int, default=SpeechConfig.mllr_max_utterances)
    ap.add_argument(
        "--mllr-enrol",
        action="store_true",
        help="speech: supervised MLLR, each voice first reads the enrolment prompts",
    )
    ap.add_argument(
        "--mllr-shift-only", action="store_true", help="speech: MLLR shift of the means only"
    )
    ap.add_argument(
        "--endpoint-lead",
        type=float,
        default=SpeechConfig.endpoint_lead_s,
        help="speech: quiet kept before the first loud frame, s (below 0: the margin)",
    )
    ap.add_argument(
        "--endpoint-snr",
        type=float,
        default=SpeechConfig.endpoint_snr,
        help="speech: quiet below this many times the input's noise level too (0: off)",
    )
    ap.add_argument(
        "--endpoint-tail-snr",
        type=float,
        default=SpeechConfig.endpoint_tail_snr,
        help="speech: after the words start, only this many times the noise level ends them",
    )
    ap.add_argument("--noise-floor", type=float, default=SpeechConfig.noise_floor_rms)
    ap.add_argument(
        "--minimise-grammar",
        action=argparse.BooleanOptionalAction,
        default=SpeechConfig.minimise_grammar,
        help="speech: search the grammars' minimal graphs (dialog.fsg)",
    )
    ap.add_argument("--beam", type=float, default=SpeechConfig.beam)
    ap.add_argument("--pbeam", type=float, default=SpeechConfig.pbeam)
    ap.add_argument("--wbeam", type=float, default=SpeechConfig.wbeam)
    ap.add_argument("--silprob", type=float, default=SpeechConfig.silprob)
    ap.add_argument("--wip", type=float, default=SpeechConfig.wip)
    ap.add_argument("--lw", type=float, default=SpeechConfig.lw, help="speech: language weight")
    args = ap.parse_args()
    if not args.speech_only:
        bench_interpreter(args.repeats)
        bench_response(args.repeats)
    if args.speech or args.speech_only:
        bench_speech(
            SpeechConfig(
                state_grammars=not args.no_state,
                espeak_pronunciations=not args.no_espeak_dict,
                exclude=()
                if args.no_exclude
                else SpeechConfig.exclude + (EXCLUDE_THAT_IS if args.exclude_that_is else ()),
                endpointing=not args.no_endpoint,
                unexpected_weight=args.unexpected_weight,
                cmn_redecode=0.0 if args.no_cmn_redecode else SpeechConfig.cmn_redecode,
                noise_floor_rms=args.noise_floor,
                endpoint_snr=args.endpoint_snr,
                endpoint_tail_snr=args.endpoint_tail_snr,
                endpoint_lead_s=args.endpoint_lead,
                wip=args.wip,
                lw=args.lw,
                minimise_grammar=args.minimise_grammar,
                beam=args.beam,
                pbeam=args.pbeam,
                wbeam=args.wbeam,
                silprob=args.silprob,
                choose_full=args.choose_full,
                choose_margin=args.choose_margin,
                choose_parallel=not args.choose_redecode,
                choose_gate=args.choose_gate,
                fsgusefiller=not args.no_filler,
                topn=args.topn,
                complete_nbest=args.complete_nbest,
                ds=args.ds,
                batch_cmn=args.batch_cmn,
                vtln=args.vtln,
                warp=args.warp,
                warp_utterances=args.warp_utterances,
                warp_grid=tuple(float(w) for w in args.warp_grid.split(",")),
                mllr=args.mllr or args.mllr_enrol,
                mllr_utterances=args.mllr_utterances,
                mllr_min_score=args.mllr_min_score,
                mllr_mult=not args.mllr_shift_only,
                mllr_weight=args.mllr_weight,
                mllr_max_utterances=args.mllr_max_utterances,
            ),
            [x for x in args.sets.split(",") if x],
            enrol=args.mllr_enrol,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
