"""Recognisers: typed text word by word, and speech with pocketsphinx in grammar mode.

The speech recogniser decodes 16 kHz mono int16 PCM against a JSGF grammar generated from the
domain grammar (:meth:`dialog.grammar.Grammar.to_jsgf`); partial hypotheses come out while
audio is still arriving, so the interpreter can work word by word as in Jindigo.

Why one module of this size: the speech recogniser's state (the decoders, the search in use,
endpointing, the speaker's warp and transform) is one object fed audio frame by frame; the
typed recogniser beside it shares its interface. Speaker adaptation is in :mod:`dialog.adapt`.
"""

from __future__ import annotations

import io
import itertools
import logging
import math
import re
import tempfile
import time
import wave
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import wraps
from pathlib import Path
from typing import TYPE_CHECKING, ParamSpec, TypeVar

import numpy as np

from bus.acts import ActKind
from bus.errors import DeviceError, InputError
from dialog.adapt import MllrAdapter
from dialog.fsg import Fsg, minimal_fsg, read_fsg
from dialog.grammar import DEFAULT_GRAMMAR, Grammar, tokenize
from dialog.speech_config import SpeechConfig as SpeechConfig

if TYPE_CHECKING:
    from pocketsphinx import Decoder

log = logging.getLogger(__name__)

SAMPLE_RATE_HZ = 16000


_P = ParamSpec("_P")
_R = TypeVar("_R")

#: The stages of a decode whose CPU time :attr:`SpeechRecognizer.cpu_s` adds up.
CPU_STAGES = (
    "endpointing",
    "front end",
    "search",
    "partial hypothesis",
    "final hypothesis",
    "completion",
    "second decode",
    "warp estimate",
)


def _stage(name: str) -> Callable[[Callable[_P, _R]], Callable[_P, _R]]:
    """Add the CPU time of a :class:`SpeechRecognizer` method to its ``cpu_s[name]``,
    less the time of the timed methods it calls (each second is counted in one stage)."""

    def wrap(f: Callable[_P, _R]) -> Callable[_P, _R]:
        @wraps(f)
        def timed(*args: _P.args, **kwargs: _P.kwargs) -> _R:
            rec = args[0]
            assert isinstance(rec, SpeechRecognizer)
            outer, rec._nested_s = rec._nested_s, 0.0
            t = time.process_time()
            try:
                return f(*args, **kwargs)
            finally:
                spent = time.process_time() - t
                rec.cpu_s[name] += spent - rec._nested_s
                rec._nested_s = outer + spent

        return timed

    return wrap


def typed_words(text: str) -> list[str]:
    """The words of a typed line, as the typed recogniser emits them one by one."""
    return tokenize(text)


def read_wav(source: str | Path | bytes) -> np.ndarray:
    """Read a WAV file (path or bytes) as 16 kHz mono int16 samples, resampling if needed.

    Returns:
        (N,) int16 samples at :data:`SAMPLE_RATE_HZ`.

    Raises:
        InputError: the file is not a PCM WAV file.
    """
    try:
        fh = io.BytesIO(source) if isinstance(source, bytes) else open(source, "rb")  # noqa: SIM115
        with fh, wave.open(fh) as w:
            rate = w.getframerate()
            width = w.getsampwidth()
            channels = w.getnchannels()
            raw = w.readframes(w.getnframes())
    except (OSError, wave.Error, EOFError) as exc:
        name = "<bytes>" if isinstance(source, bytes) else str(source)
        raise InputError(f"{name}: not a readable PCM WAV file ({exc})") from exc
    if width != 2:
        raise InputError(f"WAV sample width must be 2 bytes (int16), got {width}")
    x = np.frombuffer(raw, dtype="<i2").reshape(-1, channels).mean(axis=1)
    return resample_to_16k(x, rate)


def resample_to_16k(samples: np.ndarray, rate_hz: int) -> np.ndarray:
    """(N,) samples at ``rate_hz`` → int16 samples at 16 kHz (polyphase resampling)."""
    from math import gcd

    from scipy.signal import resample_poly

    x = np.asarray(samples, dtype=np.float64)
    if rate_hz != SAMPLE_RATE_HZ:
        g = gcd(SAMPLE_RATE_HZ, rate_hz)
        x = resample_poly(x, SAMPLE_RATE_HZ // g, rate_hz // g)
    return np.asarray(np.clip(np.round(x), -32768, 32767), dtype=np.int16)


_FRAME_SAMPLES = SAMPLE_RATE_HZ // 100  # 10 ms
_NOISE_MIN_FRAMES = 20  # input (10 ms frames) before a noise level is estimated from it

# The answers expected after each robot act (content phrase types; yes / no always).
EXPECTED_KINDS: dict[ActKind, tuple[str, ...]] = {
    ActKind.CHECK_SCENE: ("Count", "Explore"),
    ActKind.REQUEST_RESEGMENT: ("Object", "Relation", "Split", "Explore"),
    ActKind.REQUEST_MERGE: ("Merge", "Relation", "Object", "Explore"),
}

PRONUNCIATIONS_FILE = Path(__file__).with_name("pronunciations.dict")
_FULL = "full"


def _domain_pronunciations(grammar: Grammar, model_dir: Path, espeak: bool) -> dict[str, list[str]]:
    """Word → pronunciations of the grammar's words: the standard dictionary's, and with
    ``espeak`` the espeak-ng voices' (:data:`PRONUNCIATIONS_FILE`) added."""
    words = sorted(w for w in grammar.vocabulary if re.fullmatch(r"[a-z]+", w))
    prons = read_dictionary(model_dir / "en-us" / "cmudict-en-us.dict", words)
    if espeak and PRONUNCIATIONS_FILE.exists():
        for w, extra in read_dictionary(PRONUNCIATIONS_FILE, words).items():
            have = prons.setdefault(w, [])
            have.extend(p for p in extra if p not in have)
    return prons


def _decoder_settings(c: SpeechConfig, dict_path: Path) -> dict[str, object]:
    """The pocketsphinx decoder settings of ``c`` with the domain dictionary."""
    return {
        "lm": None,
        "dict": str(dict_path),
        "logfn": "/dev/null",
        "beam": c.beam,
        "wbeam": c.wbeam,
        "pbeam": c.pbeam,
        "wip": c.wip,
        "silprob": c.silprob,
        "lw": c.lw,
        "fsgusefiller": c.fsgusefiller,
        "bestpath": c.bestpath,
        "topn": c.topn,
        "ds": c.ds,
        "warp_type": "inverse_linear",
        "warp_params": f"{c.warp:g}",
    }


def _speech_grammars(grammar: Grammar, known: list[str], c: SpeechConfig) -> dict[str, str]:
    """The JSGF grammars by search name: the full one, and with ``c.state_grammars`` one per
    question kind (its expected answers). Contractions ("don't") are left to their
    expansions: ``known`` holds only dictionary words."""
    prefix = c.prefix_weight if c.prefix_weight > 0 else None
    out = {_FULL: grammar.to_jsgf(known, exclude=c.exclude, prefix_weight=prefix)}
    if c.state_grammars:
        others = c.unexpected_weight if c.unexpected_weight > 0 else None
        for act, kinds in EXPECTED_KINDS.items():
            out[act.value] = grammar.to_jsgf(
                known, exclude=c.exclude, kinds=kinds, others_weight=others, prefix_weight=prefix
            )
    return out


def _filler_dictionary(folder: Path, fillers: Sequence[str]) -> Path:
    """The acoustic model's noise dictionary with only ``fillers`` (and the utterance's start
    and end), written to ``folder``."""
    from pocketsphinx import get_model_path

    keep = {"<s>", "</s>", *fillers}
    model = Path(get_model_path()) / "en-us" / "en-us" / "noisedict"
    lines = [
        ln for ln in model.read_text().splitlines() if ln.split()[:1] and ln.split()[0] in keep
    ]
    out = folder / "noisedict"
    out.write_text("\n".join(lines) + "\n")
    return out


def read_dictionary(path: Path, words: Iterable[str]) -> dict[str, list[str]]:
    """The pronunciations of ``words`` in a CMU-format dictionary file (``word(2) PH ...``).

    Returns:
        word → its pronunciations (space-separated ARPAbet phones), in file order.
    """
    wanted = set(words)
    out: dict[str, list[str]] = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            parts = line.split()
            if len(parts) < 2:
                continue
            base = re.sub(r"\(\d+\)$", "", parts[0])
            if base in wanted:
                out.setdefault(base, []).append(" ".join(parts[1:]))
    return out


def write_dictionary(path: Path, prons: Mapping[str, Sequence[str]]) -> None:
    """Write word → pronunciations as a CMU-format dictionary (alternatives ``word(2)``)."""
    lines: list[str] = []
    for w in sorted(prons):
        for k, p in enumerate(prons[w]):
            lines.append(f"{w if k == 0 else f'{w}({k + 1})'} {p}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


class SpeechRecognizer:
    """pocketsphinx in JSGF grammar mode over the domain grammar.

    One JSGF search for the whole grammar and, with ``config.state_grammars``, one per
    dialog state of :data:`EXPECTED_KINDS`; :meth:`expect` picks the state.

    Args:
        grammar: the domain grammar (its user phrases become the JSGF grammar).
        config: decoder settings.

    Raises:
        DeviceError: pocketsphinx or its English model is missing.
    """

    def __init__(
        self, grammar: Grammar = DEFAULT_GRAMMAR, config: SpeechConfig | None = None
    ) -> None:
        self.config = config if config is not None else SpeechConfig()
        try:
            from pocketsphinx import get_model_path
        except ImportError as exc:  # pragma: no cover - pocketsphinx is a dependency
            raise DeviceError("pocketsphinx is not installed") from exc
        c = self.config
        prons = _domain_pronunciations(grammar, Path(get_model_path()), c.espeak_pronunciations)
        # the dictionary stays for the recogniser's lifetime: a decoder with a speaker's
        # transform (config.mllr) is built from the same settings later
        self._tmp = tempfile.TemporaryDirectory(prefix="interseg-asr-")
        dict_path = Path(self._tmp.name) / "domain.dict"
        write_dictionary(dict_path, prons)
        settings = _decoder_settings(c, dict_path)
        if c.fillers:
            settings["fdict"] = str(_filler_dictionary(Path(self._tmp.name), c.fillers))
        self._settings = dict(settings)
        # the chooser's second search over the whole grammar, fed alongside
        self._full_settings: dict[str, object] | None = None
        if c.state_grammars and c.choose_full and c.choose_parallel and c.choose_gate >= 0:
            if c.choose_beam > 0:
                settings.update(beam=c.choose_beam, pbeam=c.choose_beam)
            self._full_settings = dict(settings)
        self._grammars = _speech_grammars(grammar, sorted(prons), c)
        self._minimal: dict[str, Fsg] = {}  # each search's minimal graph, made once
        self.jsgf = self._grammars[_FULL]
        self._states: dict[ActKind, str] = {
            act: act.value for act in EXPECTED_KINDS if act.value in self._grammars
        }
        self._decoder, self._full = self._new_decoders(None)
        self._base = (self._decoder, self._full)  # the speaker-independent model
        self._search = _FULL
        self._in_utt = False
        self._audio: list[bytes] = []
        self._rng = np.random.default_rng(0)
        self._quiet = b""  # input since the last loud frame, not yet fed (endpointing)
        self._fed_samples = 0
        self._heard = False  # a loud frame in this utterance (endpointing)
        self._frame_rms = np.zeros(0)  # the recent input's frame RMS (noise level)
        self._cmn_start = ""
        self._full_in_utt = False
        self._warp = c.warp
        self._warp_scores = np.zeros(len(c.warp_grid))  # summed path score per factor
        self._warp_heard = 0  # utterances of this speaker in the warp estimate
        self._adapter: MllrAdapter | None = None
        if c.mllr:
            try:
                self._adapter = MllrAdapter(
                    Path(get_model_path()) / "en-us" / "en-us",
                    dict_path,
                    c.mllr_mult,
                    weight=c.mllr_weight,
                )
            except DeviceError as exc:
                log.warning("no speaker adaptation: %s", exc)
        self._mllr_heard: list[tuple[bytes, list[str]]] = []  # this speaker's, so far
        self.mllr_path: Path | None = None  # the transform in use (None: none)
        self.mllr_load_s = 0.0  # wall time spent building adapted decoders
        self._enrolled = False  # a transform from prompted utterances (enrol)
        self._last_audio = b""  # what the decoder was fed in the last utterance
        #: CPU seconds spent per stage of :data:`CPU_STAGES` since the recogniser was made
        self.cpu_s = dict.fromkeys(CPU_STAGES, 0.0)
        self._nested_s = 0.0  # CPU time of the timed calls inside the one running (_stage)

    def _new_decoders(self, mllr: Path | None) -> tuple[Decoder, Decoder | None]:
        """The decoder (every search) and the chooser's, with the MLLR transform ``mllr``."""
        from pocketsphinx import Decoder

        extra = {"mllr": str(mllr)} if mllr is not None else {}
        decoder = Decoder(**self._settings, **extra)
        # a speaker's transform keeps the JSGF graphs its settings were chosen with
        minimal = self.config.minimise_grammar and mllr is None
        for name in self._grammars:
            self._add_search(decoder, name, minimal)
        decoder.activate_search(_FULL)
        full = None
        if self._full_settings is not None:
            full = Decoder(**self._full_settings, **extra)
            self._add_search(full, _FULL, minimal)
            full.activate_search(_FULL)
        return decoder, full

    def _add_search(self, decoder: Decoder, name: str, minimal: bool) -> None:
        """Add the grammar search ``name`` to ``decoder``: the JSGF grammar, or its minimal
        graph (:mod:`dialog.fsg`, :attr:`SpeechConfig.minimise_grammar`)."""
        if not minimal:
            decoder.add_jsgf_string(name, self._grammars[name])
            return
        got = self._minimal.get(name)
        if got is None:
            with tempfile.TemporaryDirectory(prefix="interseg-fsg-") as tmp:
                path = Path(tmp) / "g.fsg"
                decoder.parse_jsgf(self._grammars[name]).writefile(str(path))
                got = minimal_fsg(*read_fsg(path.read_text()), push=self.config.fsg_push)
            self._minimal[name] = got
        start, final, trans = got
        # create_fsg takes the probabilities as the search uses them: scaled by lw
        lw = self.config.lw
        edges = [(a, b, math.exp(-c * lw), *([w] if w else [])) for a, b, c, w in trans]
        decoder.add_fsg(name, decoder.create_fsg(name, start, final, edges))

    def _use_decoders(self, decoders: tuple[Decoder, Decoder | None]) -> None:
        """Switch to other decoders, keeping the live cepstral mean and the search."""
        cmn = self._decoder.get_cmn(False)
        self._decoder, self._full = decoders
        for d in decoders:
            if d is not None:
                d.set_cmn(cmn)
        if self._decoder.current_search() != self._search:
            self._decoder.activate_search(self._search)

    def _collect_mllr(self, wait: bool) -> None:
        """Load the speaker's transform when its estimate has finished."""
        if self._adapter is None or not self._adapter.running:
            return
        path = self._adapter.poll(wait=wait)
        if path is not None:
            t = time.perf_counter()
            decoders = self._new_decoders(path)
            self._use_decoders(decoders)
            self.mllr_path = path
            self.mllr_load_s += time.perf_counter() - t
            log.debug("speaker transform %s loaded", path)

    def enrol(self, utterances: Sequence[tuple[np.ndarray, Sequence[str]]]) -> bool:
        """Supervised adaptation: the person read these prompts (int16 samples, words).

        The utterances go through the front end as when decoding (the live cepstral mean
        follows them); the transform is estimated from the prompts' words and loaded before
        this returns, and kept for the session: no unsupervised estimate, no reset on a
        jump of the cepstral mean.

        Returns:
            Whether a transform is in use (False without the tools, or if it failed).
        """
        adapter = self._adapter
        if adapter is None:
            return False
        adapter.cancel()
        heard: list[tuple[bytes, list[str]]] = []
        for samples, words in utterances:
            self.decode(samples)
            heard.append((self._last_audio, list(words)))
        adapter.start(heard)
        self._collect_mllr(wait=True)
        self._enrolled = self.mllr_path is not None
        return self._enrolled

    def _adapt(self, words: list[str], score: int, new_speaker: bool) -> None:
        """Keep a confident utterance of this speaker; start the estimate after enough."""
        adapter = self._adapter
        if adapter is None or self._enrolled:
            return
        c = self.config
        if new_speaker:
            adapter.cancel()
            self._mllr_heard = []
        heard = len(self._mllr_heard)
        if heard >= max(c.mllr_max_utterances, c.mllr_utterances) or adapter.running:
            return
        frames = max(self._decoder.n_frames(), 1)
        log.debug("mllr: score per frame %.1f", score / frames)
        if words and self._last_audio and score >= c.mllr_min_score * frames:
            self._mllr_heard.append((self._last_audio, list(words)))
        if len(self._mllr_heard) > heard and len(self._mllr_heard) % c.mllr_utterances == 0:
            adapter.start(self._mllr_heard)

    @property
    def mllr_adapt_s(self) -> float:
        """Wall time of the speaker adaptation so far: estimates (child processes) and
        loading the adapted model."""
        return (self._adapter.total_wall_s if self._adapter is not None else 0.0) + (
            self.mllr_load_s
        )

    @property
    def warp(self) -> float:
        """The front end's current warp factor (:attr:`SpeechConfig.vtln`)."""
        return self._warp

    def expect(self, act: ActKind | None) -> None:
        """Listen for the answers to the robot act ``act`` (None: any user phrase).

        Takes effect at the next utterance. Acts without a state grammar use the whole one.
        """
        search = self._states.get(act, _FULL) if act is not None else _FULL
        if search != self._search and not self._in_utt:
            self._decoder.activate_search(search)
        self._search = search

    def start(self) -> None:
        """Begin an utterance."""
        self._collect_mllr(self.config.mllr_wait)
        if self._decoder.current_search() != self._search:
            self._decoder.activate_search(self._search)
        self._cmn_start = self._decoder.get_cmn(False)
        self._decoder.start_utt()
        self._in_utt = True
        self._full_in_utt = self._full is not None and self._search != _FULL
        if self._full is not None and self._full_in_utt:
            self._full.set_cmn(self._cmn_start)  # the same start as the state search
            self._full.start_utt()
        self._audio = []
        self._rng = np.random.default_rng(0)
        self._quiet = b""
        self._heard = False
        self._fed_samples = 0

    @_stage("front end")
    def _front_end(self, pcm: bytes) -> bytes:
        rms = self.config.noise_floor_rms
        if rms <= 0 or not pcm:
            return pcm
        x = np.frombuffer(pcm[: len(pcm) // 2 * 2], dtype="<i2").astype(np.float64)
        x += self._rng.normal(0.0, rms, len(x))
        return np.clip(np.round(x), -32768, 32767).astype("<i2").tobytes()

    @_stage("endpointing")
    def _endpoint(self, pcm: bytes) -> bytes:
        """The part of ``pcm`` to decode now; quiet after the last loud frame waits."""
        c = self.config
        lead_s = c.endpoint_lead_s if c.endpoint_lead_s >= 0 else c.endpoint_margin_s
        margin = 2 * round(lead_s * SAMPLE_RATE_HZ)
        x = np.frombuffer(pcm[: len(pcm) // 2 * 2], dtype="<i2").astype(np.float64)
        frames = np.zeros(-(-len(x) // _FRAME_SAMPLES) * _FRAME_SAMPLES)
        frames[: len(x)] = x * x
        # a short last frame is judged by its own samples
        n = np.full(len(frames) // _FRAME_SAMPLES, float(_FRAME_SAMPLES))
        if len(n) and len(x) % _FRAME_SAMPLES:
            n[-1] = len(x) % _FRAME_SAMPLES
        rms = np.sqrt(frames.reshape(-1, _FRAME_SAMPLES).sum(axis=1) / np.maximum(n, 1.0))
        threshold, tail = self._loud_rms(rms)
        loud = np.flatnonzero(rms >= threshold)
        buf = self._quiet + pcm[: 2 * len(x)]
        if not len(loud):
            self._quiet = buf if self._heard else buf[len(buf) - min(margin, len(buf)) :]
            return b""
        # once the words have started (the first loud frame), only a frame above the tail
        # threshold ends the part fed
        later = loud if self._heard else loud[1:]
        strong = np.concatenate([loud[: len(loud) - len(later)], later[rms[later] >= tail]])
        offset = len(self._quiet)
        first = offset + 2 * _FRAME_SAMPLES * int(loud[0])
        if not len(strong):  # nothing above it in this input: all of it waits
            self._quiet = buf
            return b""
        end = offset + min(2 * len(x), 2 * _FRAME_SAMPLES * (int(strong[-1]) + 1))
        start = 0 if self._heard else max(0, first - margin)
        self._heard = True
        self._quiet = buf[end:]
        return buf[start:end]

    def _loud_rms(self, rms: np.ndarray) -> tuple[float, float]:
        """The RMS a frame needs to count as loud, and to end the part fed once the words
        have started (:attr:`SpeechConfig.endpoint_tail_snr`), after adding ``rms`` (this
        input's frame RMS) to the recent input the noise level is taken over."""
        c = self.config
        if c.endpoint_snr <= 0 and c.endpoint_tail_snr <= 0:
            return c.endpoint_rms, c.endpoint_rms
        # the level from earlier input only, and only once there is enough of it: the first
        # frames of a session may be speech, and their quantile is no noise level
        before = self._frame_rms
        keep = max(1, round(c.endpoint_noise_window_s * 100))
        self._frame_rms = np.concatenate([before, rms])[-keep:]
        if len(before) < _NOISE_MIN_FRAMES:
            return c.endpoint_rms, c.endpoint_rms
        noise = float(np.quantile(before, c.endpoint_noise_quantile))
        loud = max(c.endpoint_rms, c.endpoint_snr * noise)
        return loud, max(loud, c.endpoint_tail_snr * noise)

    @_stage("search")
    def _process(self, pcm: bytes) -> None:
        if pcm:
            data = self._front_end(pcm)
            self._audio.append(data)
            self._fed_samples += len(data) // 2
            self._decoder.process_raw(data, False, False)
            if self._full is not None and self._full_in_utt:
                self._full.process_raw(data, False, False)

    def feed(self, pcm: bytes) -> list[str]:
        """Feed int16 16 kHz PCM; return the words of the current partial hypothesis."""
        if not self._in_utt:
            self.start()
        self._process(self._endpoint(pcm) if self.config.endpointing else pcm)
        return self._words()

    @property
    def fed_s(self) -> float:
        """Seconds of audio the decoder was given in the current or last utterance."""
        return self._fed_samples / SAMPLE_RATE_HZ

    def in_speech(self) -> bool:
        """Whether the decoder currently hears speech (voice barge-in)."""
        return bool(self._decoder.get_in_speech())

    def finish(self) -> list[str]:
        """End the utterance; return the final words.

        With ``config.choose_full``, the whole grammar's result replaces the state
        grammar's when its path score is better by more than ``config.choose_margin``;
        without, when a state grammar heard nothing, the utterance is decoded again against
        the whole grammar (the person answered something unexpected).
        """
        if not self._in_utt:
            return []
        margin = 2 * round(self.config.endpoint_margin_s * SAMPLE_RATE_HZ)
        self._process(self._quiet[:margin])
        self._quiet = b""
        words, score = self._end_utt()
        used_cmn = self._cmn_start  # the mean this result was decoded with
        cmn = _cmn(self._decoder.get_cmn(True))
        start = _cmn(self._cmn_start)
        moved = float(np.linalg.norm(cmn - start)) if len(cmn) == len(start) else 0.0
        redecoded = 0 < self.config.cmn_redecode < moved and bool(self._audio)
        new_speaker = redecoded  # the first utterance, or another speaker
        if redecoded:
            log.debug("cepstral mean moved by %.1f: decoding again", moved)
            if self.mllr_path is not None and not self._enrolled:
                # a new speaker: the speaker-independent model
                self._use_decoders(self._base)
                self.mllr_path = None
            if self.config.batch_cmn:
                words, score = self._decode_batch(self._search)
                used_cmn = self._decoder.get_cmn(False)  # this utterance's own mean
                self._set_warp(self._warp, used_cmn)  # the live mean from there on
            else:
                used_cmn = self._decoder.get_cmn(False)
                words, score = self._redecode(self._decoder, self._search)
        if self.config.vtln and self._audio:
            if redecoded:  # a new speaker, or the first one
                self._warp_scores[:] = 0.0
                self._warp_heard = 0
            if words and self._warp_heard < self.config.warp_utterances:
                before = self._warp
                self._estimate_warp(words)
                if self._warp != before:
                    used_cmn = self._decoder.get_cmn(False)
                    words, score = self._redecode(self._decoder, self._search)
                    redecoded = True
        if self.config.complete_nbest > 0 and words and self._audio:
            words = self._complete(words)
        if self._search != _FULL and self._audio:
            gate = self.config.choose_gate
            frames = max(self._decoder.n_frames(), 1)
            if self.config.choose_full and (gate >= 0 or not words or score < gate * frames):
                words = self._choose(words, score, used_cmn, redecoded)
            elif not words:
                words, _ = self._redecode(self._decoder, _FULL)
                self._decoder.activate_search(self._search)
        self._last_audio = b"".join(self._audio)
        self._adapt(words, score, new_speaker)
        self._audio = []
        return words

    @_stage("final hypothesis")
    def _end_utt(self) -> tuple[list[str], int]:
        """End the utterance in the decoder(s); the words and path score of its result."""
        self._decoder.end_utt()
        self._in_utt = False
        if self._full is not None and self._full_in_utt:
            self._full.end_utt()
            self._full_in_utt = False
        # with pocketsphinx's best-path search on, the final hypothesis builds the lattice
        return _result(self._decoder)

    def is_sentence(self, words: Sequence[str]) -> bool:
        """Whether ``words`` are a whole sentence of the grammar searched now
        (:meth:`expect`), not only the start of one."""
        fsg = self._decoder.get_fsg(self._search)
        return fsg is not None and bool(fsg.accept(" ".join(words)))

    @_stage("completion")
    def _complete(self, words: list[str]) -> list[str]:
        """``words``, or the best N-best entry that is a whole sentence of the search's
        grammar when ``words`` is not (:attr:`SpeechConfig.complete_nbest`)."""
        if self._decoder.get_fsg(self._search) is None or self.is_sentence(words):
            return words
        try:
            entries = itertools.islice(self._decoder.nbest(), self.config.complete_nbest)
            for h in entries:
                if h is None:  # the binding ends a short N-best list with None
                    break
                got = _words_of(h.hypstr)
                if got and got != words and self.is_sentence(got):
                    log.debug("best path %s ends inside a phrase: %s", words, got)
                    return got
        except RuntimeError as exc:  # pragma: no cover - no lattice for this utterance
            log.debug("no n-best list: %s", exc)
        return words

    def _choose(self, words: list[str], score: int, cmn: str, redecoded: bool) -> list[str]:
        """The state grammar's words, or the whole grammar's when they score better."""
        if self._full is not None and not redecoded:
            full_words, full_score = _result(self._full)
        else:
            decoder = self._full if self._full is not None else self._decoder
            after = self._decoder.get_cmn(False)
            decoder.set_cmn(cmn)
            full_words, full_score = self._redecode(decoder, _FULL)
            decoder.set_cmn(after)
            if decoder is self._decoder:
                self._decoder.activate_search(self._search)
        if full_words and (not words or full_score > score + self.config.choose_margin):
            log.debug("whole grammar %d > state %d: %s", full_score, score, full_words)
            return full_words
        return words

    def _set_warp(self, warp: float, cmn: str) -> None:
        """Rebuild the front end(s) with the warp factor ``warp``, starting from mean ``cmn``."""
        for decoder in (self._decoder, self._full):
            if decoder is not None:
                decoder.config["warp_params"] = f"{warp:g}"
                decoder.reinit_feat()  # this also resets the cepstral mean
                decoder.set_cmn(cmn)
        self._warp = warp

    @_stage("warp estimate")
    def _estimate_warp(self, words: list[str]) -> None:
        """Add this utterance's alignment scores per warp factor; keep the best factor.

        Each factor's alignment normalises the cepstra by their mean over the utterance
        (batch), so the scores do not depend on the live mean. The decoder is left with the
        best factor, its search reactivated and its live mean as it was.
        """
        grid = self.config.warp_grid
        kept = self._decoder.get_cmn(False)
        data = b"".join(self._audio)
        scores = np.zeros(len(grid))
        try:
            for k, w in enumerate(grid):
                self._set_warp(w, kept)  # this also turns batch CMN back on
                self._decoder.set_align_text(" ".join(words))
                self._decoder.start_utt()
                self._decoder.process_raw(data, False, True)  # the whole utterance: batch CMN
                self._decoder.end_utt()
                scores[k] = _result(self._decoder)[1]
        except RuntimeError as exc:  # pragma: no cover - the words come from the dictionary
            log.debug("no warp estimate: %s", exc)
        else:
            self._warp_scores += scores
            self._warp_heard += 1
        best = float(grid[int(np.argmax(self._warp_scores))]) if self._warp_heard else self._warp
        log.debug("warp scores %s: %g", self._warp_scores.tolist(), best)
        # the live mean stays: a mean from this utterance alone (batch) decoded worse
        self._set_warp(best, kept)
        self._decoder.activate_search(self._search)

    @_stage("second decode")
    def _decode_batch(self, search: str) -> tuple[list[str], int]:
        """Decode the buffered utterance again, its cepstra normalised by their own mean."""
        self._set_warp(self._warp, self._decoder.get_cmn(False))  # back to batch CMN
        if self._decoder.current_search() != search:
            self._decoder.activate_search(search)
        self._decoder.start_utt()
        self._decoder.process_raw(b"".join(self._audio), False, True)
        self._decoder.end_utt()
        return _result(self._decoder)

    @_stage("second decode")
    def _redecode(self, decoder: Decoder, search: str) -> tuple[list[str], int]:
        """Decode the buffered utterance again (same audio, the decoder's current mean)."""
        if decoder.current_search() != search:
            decoder.activate_search(search)
        decoder.start_utt()
        step = 2 * self.config.chunk_samples
        data = b"".join(self._audio)
        for k in range(0, len(data), step):
            decoder.process_raw(data[k : k + step], False, False)
        decoder.end_utt()
        return _result(decoder)

    @_stage("partial hypothesis")
    def _words(self) -> list[str]:
        return _result(self._decoder)[0]

    def decode(self, samples: np.ndarray) -> list[str]:
        """Decode a whole utterance of (N,) int16 16 kHz samples; return its words."""
        self.start()
        data = np.asarray(samples, dtype="<i2").tobytes()
        step = 2 * self.config.chunk_samples
        for k in range(0, len(data), step):
            self.feed(data[k : k + step])
        return self.finish()

    def decode_wav(self, source: str | Path | bytes) -> list[str]:
        """Decode a WAV file (any rate; resampled to 16 kHz)."""
        return self.decode(read_wav(source))


def _result(decoder: Decoder) -> tuple[list[str], int]:
    """The words of a decoder's best hypothesis (no fillers) and its path score."""
    h = decoder.hyp()
    if h is None or not h.hypstr:
        return [], 0
    words = _words_of(h.hypstr)
    # the binding gives the score as a probability; back to the decoder's log units
    return words, int(decoder.get_logmath().log(h.best_score))


def _words_of(hypstr: str) -> list[str]:
    """The words of a hypothesis string without silences and fillers."""
    return [w for w in hypstr.split() if not w.startswith("<") and not w.startswith("[")]


def _cmn(text: str) -> np.ndarray:
    """pocketsphinx's cepstral mean ("40,3,-1,…") as a vector (empty if unreadable)."""
    try:
        return np.array([float(v) for v in text.split(",")])
    except ValueError:
        return np.zeros(0)
