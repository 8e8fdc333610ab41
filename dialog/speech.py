"""Speech input and output devices: espeak-ng out, a microphone in (both optional).

Speech out runs the ``espeak-ng`` program (Debian package ``espeak-ng``); it can be stopped
mid-utterance for barge-in. The microphone is read through ``arecord`` (ALSA) and opened only
when first used. Neither is needed for typed dialogs or for tests, which skip when
``espeak-ng`` is absent.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import time
from dataclasses import dataclass

import numpy as np

from bus.errors import ConfigError, DeviceError

log = logging.getLogger(__name__)

ESPEAK = "espeak-ng"


def espeak_available() -> bool:
    """Whether the ``espeak-ng`` program is installed."""
    return shutil.which(ESPEAK) is not None


@dataclass(frozen=True)
class Voice:
    """An espeak-ng voice.

    Attributes:
        name: espeak-ng voice (``en-us``, ``en-gb``, ``en-us+f3`` …).
        speed_wpm: words per minute.
        pitch: 0–99.
    """

    name: str = "en-us"
    speed_wpm: int = 160
    pitch: int = 50

    def args(self) -> list[str]:
        """The espeak-ng command-line options."""
        return ["-v", self.name, "-s", str(self.speed_wpm), "-p", str(self.pitch)]


def synthesize(text: str, voice: Voice | None = None) -> bytes:
    """The WAV bytes (espeak-ng's own rate, 22.05 kHz mono int16) of ``text``.

    Raises:
        DeviceError: espeak-ng is missing or failed.
    """
    v = voice if voice is not None else Voice()
    if not espeak_available():
        raise DeviceError("espeak-ng is not installed (apt-get install espeak-ng)")
    try:
        res = subprocess.run(
            [ESPEAK, *v.args(), "--stdout", text], capture_output=True, check=True, timeout=30
        )
    except (subprocess.SubprocessError, OSError) as exc:
        raise DeviceError(f"espeak-ng failed on {text!r}: {exc}") from exc
    return res.stdout


class SpeechOutput:
    """Speaks through espeak-ng; :meth:`stop` cuts it off (barge-in).

    Args:
        voice: the voice.
    """

    def __init__(self, voice: Voice | None = None) -> None:
        if not espeak_available():
            raise DeviceError("espeak-ng is not installed (apt-get install espeak-ng)")
        self.voice = voice if voice is not None else Voice()
        self._proc: subprocess.Popen[bytes] | None = None
        self._t0 = 0.0
        self._expected_s = 0.0

    def start(self, text: str, n_words: int) -> None:
        """Start saying ``text`` (``n_words`` words) and return at once."""
        self.stop()
        self._t0 = time.monotonic()
        self._expected_s = max(0.3, 60.0 * n_words / self.voice.speed_wpm)
        self._proc = subprocess.Popen(
            [ESPEAK, *self.voice.args(), text],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    def playing(self) -> bool:
        """Whether speech is still playing."""
        return self._proc is not None and self._proc.poll() is None

    def fraction_said(self) -> float:
        """Estimated part of the utterance said so far (0…1), from the speaking rate."""
        if not self.playing():
            return 1.0
        return min(1.0, (time.monotonic() - self._t0) / self._expected_s)

    def stop(self) -> None:
        """Stop speaking now."""
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        self._proc = None


class Microphone:
    """16 kHz mono int16 audio from an ALSA input (``device``, e.g. ``plughw:1``; default the
    system's), opened on first read."""

    def __init__(self, chunk_samples: int = 480, device: str | None = None) -> None:
        self.chunk_samples = chunk_samples
        self.device = device
        self._proc: subprocess.Popen[bytes] | None = None

    def _open(self) -> subprocess.Popen[bytes]:
        if self._proc is None:
            if shutil.which("arecord") is None:
                raise DeviceError("no microphone: the ALSA 'arecord' program is not installed")
            dev = ["-D", self.device] if self.device else []
            self._proc = subprocess.Popen(
                ["arecord", "-q", *dev, "-f", "S16_LE", "-r", "16000", "-c", "1", "-t", "raw"],
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
            )
        return self._proc

    def read(self) -> bytes:
        """One chunk of PCM (blocks until it is recorded).

        Raises:
            DeviceError: the microphone stopped.
        """
        proc = self._open()
        assert proc.stdout is not None
        data = proc.stdout.read(2 * self.chunk_samples)
        if not data:
            raise DeviceError("the microphone stopped delivering audio")
        return data

    def close(self) -> None:
        """Stop recording."""
        if self._proc is not None:
            self._proc.terminate()
            self._proc.wait(timeout=1.0)
            self._proc = None


def is_speech(pcm: bytes, threshold_rms: float = 700.0) -> bool:
    """A simple energy voice-activity test of one chunk of int16 PCM."""
    x = np.frombuffer(pcm, dtype="<i2").astype(np.float64)
    return bool(len(x) and np.sqrt(np.mean(x * x)) > threshold_rms)


# ---------------------------------------------------------------- espeak-ng → ARPAbet

# espeak-ng's English phoneme mnemonics (``espeak-ng -x``) as CMU / ARPAbet phones. The
# r-coloured vowels differ between the American voice (rhotic) and the British one.
_RHOTIC: dict[str, tuple[str, ...]] = {
    "i@3r": ("IH", "R"),
    "i@3": ("IH", "R"),
    "3r": ("ER",),
    "3:": ("ER",),
    "3": ("ER",),
    "A@": ("AA", "R"),
    "e@": ("EH", "R"),
    "O@": ("AO", "R"),
    "o@": ("AO", "R"),
    "U@": ("UH", "R"),
    "aI@": ("AY", "ER"),
    "aU@": ("AW", "ER"),
    "i@": ("IH",),
}
_NON_RHOTIC: dict[str, tuple[str, ...]] = {
    "i@3r": ("IH", "AH", "R"),
    "i@3": ("IH", "AH"),
    "3r": ("AH", "R"),
    "3:": ("ER",),
    "3": ("AH",),
    "A@": ("AA",),
    "e@": ("EH",),
    "O@": ("AO",),
    "o@": ("AO",),
    "U@": ("UH",),
    "aI@": ("AY", "AH"),
    "aU@": ("AW", "AH"),
    "i@": ("IH", "AH"),
}
_COMMON: dict[str, tuple[str, ...]] = {
    "a#": ("AH",),
    "@L": ("AH", "L"),
    "@": ("AH",),
    "a": ("AE",),
    "aI": ("AY",),
    "aU": ("AW",),
    "A:": ("AA",),
    "A": ("AA",),
    "E": ("EH",),
    "eI": ("EY",),
    "i:": ("IY",),
    "i": ("IY",),
    "I": ("IH",),
    "0": ("AA",),
    "O:": ("AO",),
    "O": ("AO",),
    "OI": ("OY",),
    "oU": ("OW",),
    "u:": ("UW",),
    "U": ("UH",),
    "V": ("AH",),
    "tS": ("CH",),
    "dZ": ("JH",),
    "T": ("TH",),
    "D": ("DH",),
    "S": ("SH",),
    "Z": ("ZH",),
    "N": ("NG",),
    "h": ("HH",),
    "j": ("Y",),
    "L": ("AH", "L"),
    **{c: (c.upper(),) for c in "pbtdkgfvszmnlrw"},
}
_IGNORED = frozenset("',%=_-;#2 ")


def espeak_phonemes(word: str, voice: str = "en-us") -> str:
    """espeak-ng's phoneme mnemonics for ``word`` (``espeak-ng -q -x``), e.g. ``j'EloU``.

    Raises:
        DeviceError: espeak-ng is missing or failed.
    """
    if not espeak_available():
        raise DeviceError("espeak-ng is not installed (apt-get install espeak-ng)")
    try:
        res = subprocess.run(
            [ESPEAK, "-q", "-x", "-v", voice, word],
            capture_output=True,
            check=True,
            text=True,
            timeout=30,
        )
    except (subprocess.SubprocessError, OSError) as exc:
        raise DeviceError(f"espeak-ng failed on {word!r}: {exc}") from exc
    return res.stdout.strip()


def espeak_to_arpabet(phonemes: str, rhotic: bool = True) -> list[str]:
    """espeak-ng phoneme mnemonics → ARPAbet phones (stress and syllable marks dropped).

    Args:
        phonemes: ``espeak-ng -x`` output for one word, e.g. ``j'EloU``.
        rhotic: read r-coloured vowels the American way (``3`` → ER) rather than the
            British one (``3`` → AH).

    Raises:
        ConfigError: a phoneme has no ARPAbet equivalent in the table.
    """
    table = {**_COMMON, **(_RHOTIC if rhotic else _NON_RHOTIC)}
    keys = sorted(table, key=len, reverse=True)
    out: list[str] = []
    i = 0
    while i < len(phonemes):
        for k in keys:
            if phonemes.startswith(k, i):
                out.extend(table[k])
                i += len(k)
                break
        else:
            if phonemes[i] not in _IGNORED and phonemes[i] != ":":
                raise ConfigError(f"espeak phonemes {phonemes!r}: unknown {phonemes[i:]!r}")
            i += 1
    return out


# the voices whose pronunciations the recogniser's dictionary adds: (voice, rhotic)
PRONUNCIATION_VOICES: tuple[tuple[str, bool], ...] = (("en-us", True), ("en-gb", False))


def espeak_pronunciations(words: list[str]) -> dict[str, list[str]]:
    """ARPAbet pronunciations of ``words`` as the espeak-ng voices say them.

    Returns:
        word → distinct pronunciations (space-separated phones), one per voice at most.

    Raises:
        DeviceError: espeak-ng is missing or failed.
    """
    out: dict[str, list[str]] = {}
    for w in words:
        prons: list[str] = []
        for voice, rhotic in PRONUNCIATION_VOICES:
            p = " ".join(espeak_to_arpabet(espeak_phonemes(w, voice), rhotic))
            if p and p not in prons:
                prons.append(p)
        out[w] = prons
    return out
