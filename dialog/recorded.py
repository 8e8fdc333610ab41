"""Recorded audio in place of a microphone and a loudspeaker, on one shared audio clock.

``interseg ask --voice --audio-in a.wav b.wav …`` runs the spoken dialog exactly as with a
microphone — voice-activity endpointing, pocketsphinx in the state grammar, barge-in — but the
person's answers come from recordings: each file is the person's next answer and starts
``gap_s`` after the robot stops talking (the person waits for the robot), or, for a file
listed with ``--barge-in``, ``gap_s`` after the robot *starts* talking, so it interrupts.
``--speech-out DIR`` writes what the robot says as WAV files instead of playing it.

The microphone and the loudspeaker share an :class:`AudioClock` that advances by the audio
read, so a session runs as fast as the decoder allows and behaves the same on every run
(playback "lasts" as long as its audio, measured in microphone samples, not wall time).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bus.errors import InputError
from dialog.recognizer import SAMPLE_RATE_HZ, read_wav
from dialog.speech import Voice, synthesize

log = logging.getLogger(__name__)


class AudioClock:
    """Seconds of audio since the start (advanced by the microphone)."""

    def __init__(self) -> None:
        self.samples = 0

    @property
    def t(self) -> float:
        """Now, in seconds of audio."""
        return self.samples / SAMPLE_RATE_HZ


@dataclass(frozen=True)
class Recording:
    """One answer of the person.

    Attributes:
        path: the WAV file.
        samples: 16 kHz mono int16.
        barge_in: starts while the robot is talking instead of after it.
    """

    path: Path
    samples: np.ndarray
    barge_in: bool = False


def load_recordings(paths: list[Path], barge_in: frozenset[Path] = frozenset()) -> list[Recording]:
    """Read the answer files (any WAV rate, mono or stereo; resampled to 16 kHz).

    Raises:
        InputError: a file is missing or not a WAV file (the message names it).
    """
    out = []
    for p in paths:
        if not p.is_file():
            raise InputError(f"{p}: no such audio file")
        pcm = read_wav(p)  # InputError naming the file when it is not a PCM WAV
        out.append(Recording(p, pcm, p in barge_in))
    return out


class FileSpeechOutput:
    """A loudspeaker on the audio clock: an utterance "plays" for its audio's duration.

    Args:
        clock: the shared clock.
        voice: espeak-ng voice of the robot.
        out_dir: when given, each utterance is written there as ``NNN.wav``.
    """

    def __init__(self, clock: AudioClock, voice: Voice | None = None, out_dir: Path | None = None):
        self.clock = clock
        self.voice = voice if voice is not None else Voice()
        self.out_dir = out_dir
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
        self.count = 0
        self._t0 = 0.0
        self._dur = 0.0
        self.started_at: float | None = None
        self.stopped_at: float | None = None

    def start(self, text: str, n_words: int) -> None:
        """Start "saying" ``text`` now."""
        wav = synthesize(text, self.voice)
        pcm = read_wav(wav)
        self.count += 1
        if self.out_dir is not None:
            (self.out_dir / f"{self.count:03d}.wav").write_bytes(wav)
        self._t0 = self.clock.t
        self._dur = len(pcm) / SAMPLE_RATE_HZ
        self.started_at = self._t0
        self.stopped_at = None

    def playing(self) -> bool:
        """Whether the utterance is still playing on the clock."""
        return self.stopped_at is None and self.clock.t < self._t0 + self._dur

    def fraction_said(self) -> float:
        """Part of the utterance played so far (0…1)."""
        if self._dur <= 0.0:
            return 1.0
        end = self.stopped_at if self.stopped_at is not None else self.clock.t
        return float(min(1.0, max(0.0, (end - self._t0) / self._dur)))

    def stop(self) -> None:
        """Cut the utterance off now (barge-in)."""
        if self.playing():
            self.stopped_at = self.clock.t

    def finished_at(self) -> float | None:
        """When the last utterance ended (or was cut off); None while it plays."""
        if self.started_at is None:
            return None
        if self.stopped_at is not None:
            return self.stopped_at
        end = self._t0 + self._dur
        return end if self.clock.t >= end else None


class RecordedMicrophone:
    """The person's answers from recordings, with quiet room noise in between.

    Args:
        recordings: the answers, in order.
        clock: the shared clock (advanced by every read).
        output: the loudspeaker, to know when the robot talks.
        gap_s: pause before an answer (after the robot stops; for a barge-in file, after it
            starts).
        tail_s: quiet after the last answer before the input ends.
        chunk_samples: samples per read.
        noise_rms: level of the room noise between answers.
        seed: of the room noise.
    """

    def __init__(
        self,
        recordings: list[Recording],
        clock: AudioClock,
        output: FileSpeechOutput,
        gap_s: float = 0.5,
        tail_s: float = 3.0,
        chunk_samples: int = 480,
        noise_rms: float = 30.0,
        seed: int = 0,
    ) -> None:
        self.pending = list(recordings)
        self.clock = clock
        self.output = output
        self.gap_s = gap_s
        self.tail_s = tail_s
        self.chunk_samples = chunk_samples
        self.noise_rms = noise_rms
        self._rng = np.random.default_rng(seed)
        self._current: np.ndarray | None = None
        self._pos = 0
        self._last_end = 0.0

    def _noise(self, n: int) -> np.ndarray:
        return np.clip(self._rng.normal(0.0, self.noise_rms, n), -32768, 32767).astype(np.int16)

    def _due(self) -> bool:
        nxt = self.pending[0]
        if nxt.barge_in and self.output.playing():
            assert self.output.started_at is not None
            return self.clock.t >= self.output.started_at + self.gap_s
        done = self.output.finished_at()
        since = max(done if done is not None else 0.0, self._last_end)
        return done is not None and self.clock.t >= since + self.gap_s

    def read(self) -> bytes:
        """One chunk of 16 kHz int16 PCM.

        Raises:
            EOFError: every recording was played and ``tail_s`` of quiet followed.
        """
        n = self.chunk_samples
        if self._current is None and self.pending and self._due():
            self._current = self.pending.pop(0).samples
            self._pos = 0
        if self._current is not None:
            part = self._current[self._pos : self._pos + n]
            self._pos += n
            if self._pos >= len(self._current):
                self._current = None
                self._last_end = self.clock.t + len(part) / SAMPLE_RATE_HZ
            chunk = np.concatenate([part, self._noise(n - len(part))]) if len(part) < n else part
        else:
            over = not self.pending and not self.output.playing()
            if over and self.clock.t > self._last_end + self.tail_s:
                raise EOFError("the recorded answers are over")
            chunk = self._noise(n)
        self.clock.samples += n
        return np.asarray(chunk, dtype="<i2").tobytes()

    def close(self) -> None:
        """Nothing to release."""
