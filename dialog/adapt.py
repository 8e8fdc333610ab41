"""Per-speaker MLLR adaptation of pocketsphinx's acoustic model with sphinxtrain.

The standard CMU Sphinx speaker adaptation: the audio of a few utterances of one speaker and
the words heard in them are aligned to the acoustic model by sphinxtrain's ``bw``
(Baum-Welch statistics), ``mllr_solve`` estimates one global linear transform of the
Gaussian means from those statistics, and pocketsphinx decodes with the transformed model
(its ``mllr`` setting). Unsupervised: the words are the recogniser's own.

The tools come from the Debian packages ``sphinxtrain`` (``bw``, ``mllr_solve``),
``sphinxbase-utils`` (``sphinx_fe``) and ``pocketsphinx`` (``pocketsphinx_mdef_convert``).
pocketsphinx's wheel ships its model with a binary model definition and quantised mixture
weights (``sendump``); ``bw`` wants a text model definition and float mixture weights, which
:class:`MllrAdapter` writes once from them.

The estimate runs as a child process (no thread): :meth:`MllrAdapter.start` launches it and
returns at once, :meth:`MllrAdapter.poll` collects the transform.
"""

from __future__ import annotations

import logging
import shutil
import struct
import subprocess
import tempfile
import time
import wave
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bus.errors import DeviceError

log = logging.getLogger(__name__)

SPHINXTRAIN_DIR = Path("/usr/lib/sphinxtrain")
DEBIAN_PACKAGES = ("sphinxtrain", "sphinxbase-utils", "pocketsphinx")
_TOOLS = ("sphinx_fe", "bw", "mllr_solve", "pocketsphinx_mdef_convert")
# What a person reads for supervised adaptation (``interseg ask --voice --enrol``, bench
# --mllr-enrol): domain words, none of the bench sentences.
ENROL_PROMPTS = (
    "the orange box is on top of the green one",
    "the small red one is behind the big blue one",
    "no there are eight pieces",
)


def find_tool(name: str) -> str | None:
    """The path of a sphinxtrain / sphinxbase tool (PATH, then sphinxtrain's libexec)."""
    found = shutil.which(name)
    if found is not None:
        return found
    candidate = SPHINXTRAIN_DIR / name
    return str(candidate) if candidate.is_file() else None


def missing_tools() -> list[str]:
    """The adaptation tools that are not installed."""
    return [t for t in _TOOLS if find_tool(t) is None]


def read_sendump(path: Path) -> np.ndarray:
    """pocketsphinx's quantised mixture weights as probabilities.

    The file (``mk_s2sendump -pocketsphinx yes``, no clusters): a header of length-prefixed
    strings ended by a zero length, the number of codewords and of senones (int32), then
    one byte per (feature stream, codeword, senone): minus the weight's log (base 1.0001)
    shifted right by 10 bits.

    Returns:
        (n_senones, n_streams, n_codewords) float64 weights, each row summing to 1.

    Raises:
        DeviceError: the file is not in that format.
    """
    data = path.read_bytes()
    offset = 0
    streams = 0
    clusters = 0
    while True:
        (n,) = struct.unpack_from("<i", data, offset)
        offset += 4
        if n == 0:
            break
        text = data[offset : offset + n - 1].decode("ascii", "replace")
        offset += n
        key, _, value = text.partition(" ")
        if key == "feature_count":
            streams = int(value)
        elif key == "cluster_count":
            clusters = int(value)
    n_codewords, n_senones = struct.unpack_from("<ii", data, offset)
    offset += 8
    size = streams * n_codewords * n_senones
    if clusters != 0 or streams <= 0 or len(data) - offset != size:
        raise DeviceError(f"{path}: not an unclustered pocketsphinx sendump file")
    q = np.frombuffer(data, dtype=np.uint8, count=size, offset=offset)
    logw = -(q.astype(np.float64) * 1024.0) * np.log(1.0001)
    w = np.exp(logw).reshape(streams, n_codewords, n_senones).transpose(2, 0, 1)
    return np.asarray(w / w.sum(axis=2, keepdims=True))


def write_mixture_weights(weights: np.ndarray, path: Path) -> None:
    """Write (n_senones, n_streams, n_codewords) weights as a sphinxtrain s3 ``mixw`` file."""
    n_sen, n_streams, n_cw = weights.shape
    with open(path, "wb") as fh:
        fh.write(b"s3\nversion 1.0\nendhdr\n")
        fh.write(struct.pack("<I", 0x11223344))  # byte order
        fh.write(struct.pack("<iiii", n_sen, n_streams, n_cw, weights.size))
        fh.write(np.asarray(weights, dtype="<f4").tobytes())


def read_feat_params(path: Path) -> dict[str, str]:
    """A model's ``feat.params`` (``-name value`` lines) as name → value."""
    out: dict[str, str] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0].startswith("-"):
            out[parts[0][1:]] = parts[1]
    return out


_FRONT_END = ("lowerf", "upperf", "nfilt", "transform", "lifter", "remove_noise")


class MllrAdapter:
    """Estimates a global MLLR transform from utterances of one speaker, in a child process.

    Args:
        model_dir: pocketsphinx's acoustic model (``means``, ``variances``, ``mdef``,
            ``sendump``, ``transition_matrices``, ``noisedict``, ``feat.params``).
        dictionary: the pronunciation dictionary the words come from.
        multiplicative: estimate the full matrix (13 × 13 per stream) and the shift; off,
            only the shift of the means (fewer parameters for little data).
        weight: the transform is moved towards the identity by this (:func:`shrink_mllr`).
        timeout_s: an estimate running longer than this is killed (bw retries a missing
            feature file for ever).

    Raises:
        DeviceError: a tool is missing (:func:`missing_tools`).
    """

    def __init__(
        self,
        model_dir: Path,
        dictionary: Path,
        multiplicative: bool = True,
        timeout_s: float = 30.0,
        weight: float = 1.0,
    ) -> None:
        missing = missing_tools()
        if missing:
            raise DeviceError(
                "speaker adaptation needs "
                + ", ".join(missing)
                + " (Debian packages "
                + ", ".join(DEBIAN_PACKAGES)
                + ")"
            )
        self.model_dir = model_dir
        self.dictionary = dictionary
        self.multiplicative = multiplicative
        self.timeout_s = timeout_s
        self.weight = weight
        self._tmp = tempfile.TemporaryDirectory(prefix="interseg-mllr-")
        self.workdir = Path(self._tmp.name)
        self._prepared = False
        self._proc: subprocess.Popen[bytes] | None = None
        self._out: Path | None = None
        self._started = 0.0
        self._jobs = 0
        self.last_wall_s = 0.0  # wall time of the last finished estimate (start to poll)
        self.total_wall_s = 0.0

    def _prepare(self) -> None:
        """The text model definition and float mixture weights ``bw`` needs (once)."""
        if self._prepared:
            return
        mdef = self.workdir / "mdef.txt"
        convert = find_tool("pocketsphinx_mdef_convert")
        assert convert is not None
        subprocess.run(
            [convert, "-text", str(self.model_dir / "mdef"), str(mdef)],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        write_mixture_weights(
            read_sendump(self.model_dir / "sendump"), self.workdir / "mixture_weights"
        )
        self._prepared = True

    @property
    def running(self) -> bool:
        """Whether an estimate was started and not yet collected by :meth:`poll`."""
        return self._proc is not None

    def start(self, utterances: Sequence[tuple[bytes, Sequence[str]]]) -> None:
        """Launch the estimate from (16 kHz int16 PCM, words) pairs; return at once.

        A running estimate is cancelled first.
        """
        self.cancel()
        t = time.perf_counter()
        self._prepare()
        self._jobs += 1
        job = self.workdir / f"job{self._jobs}"
        job.mkdir()
        names: list[str] = []
        lines: list[str] = []
        for k, (pcm, words) in enumerate(utterances):
            name = f"u{k}"
            with wave.open(str(job / f"{name}.wav"), "wb") as w:
                w.setnchannels(1)
                w.setsampwidth(2)
                w.setframerate(16000)
                w.writeframes(pcm)
            names.append(name)
            lines.append(f"<s> {' '.join(words)} </s> ({name})")
        (job / "ctl").write_text("\n".join(names) + "\n", encoding="utf-8")
        (job / "lsn").write_text("\n".join(lines) + "\n", encoding="utf-8")
        (job / "acc").mkdir()
        self._out = job / "mllr_matrix"
        params = read_feat_params(self.model_dir / "feat.params")
        m = self.model_dir
        fe = [find_tool("sphinx_fe"), "-samprate", "16000", "-mswav", "yes"]
        for key in _FRONT_END:
            if key in params:
                fe += [f"-{key}", params[key]]
        fe += ["-c", "ctl", "-di", ".", "-do", ".", "-ei", "wav", "-eo", "mfc"]
        bw = [
            find_tool("bw"),
            "-moddeffn", str(self.workdir / "mdef.txt"),
            "-meanfn", str(m / "means"),
            "-varfn", str(m / "variances"),
            "-mixwfn", str(self.workdir / "mixture_weights"),
            "-tmatfn", str(m / "transition_matrices"),
            "-ts2cbfn", ".ptm." if params.get("model", "ptm") == "ptm" else ".cont.",
            "-feat", params.get("feat", "1s_c_d_dd"),
            "-cmn", "current",
            "-agc", params.get("agc", "none"),
            "-varnorm", params.get("varnorm", "no"),
            "-meanreest", "yes", "-varreest", "no", "-mixwreest", "no", "-tmatreest", "no",
            "-timing", "no",
            "-dictfn", str(self.dictionary),
            "-fdictfn", str(m / "noisedict"),
            "-ctlfn", "ctl", "-lsnfn", "lsn", "-cepdir", ".", "-cepext", "mfc",
            "-accumdir", "acc",
        ]  # fmt: skip
        if "svspec" in params:
            bw += ["-svspec", params["svspec"]]
        solve = [
            find_tool("mllr_solve"),
            "-meanfn", str(m / "means"),
            "-varfn", str(m / "variances"),
            "-mllrmult", "yes" if self.multiplicative else "no",
            "-accumdir", "acc",
            "-outmllrfn", "mllr_matrix",
        ]  # fmt: skip
        script = " && ".join(
            " ".join(_quote(str(a)) for a in cmd) + " >>log 2>&1" for cmd in (fe, bw, solve)
        )
        self._proc = subprocess.Popen(["sh", "-c", script], cwd=job)
        self._started = t

    def poll(self, wait: bool = False) -> Path | None:
        """The transform of the started estimate once it has finished, else None.

        Args:
            wait: block until it has finished.

        Returns:
            The MLLR file (once; later calls return None until the next :meth:`start`), or
            None when nothing finished or the estimate failed (logged).
        """
        proc = self._proc
        if proc is None:
            return None
        if wait:
            try:
                proc.wait(timeout=self.timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        elif proc.poll() is None:
            if time.perf_counter() - self._started < self.timeout_s:
                return None
            proc.kill()
            proc.wait()
        self._proc = None
        self.last_wall_s = time.perf_counter() - self._started
        self.total_wall_s += self.last_wall_s
        out = self._out
        if proc.returncode != 0 or out is None or not out.is_file() or _has_nan(out):
            log.warning("speaker adaptation failed (see %s)", out.parent / "log" if out else "")
            return None
        if self.weight != 1.0:
            try:
                shrink_mllr(out, self.weight)
            except DeviceError as exc:
                log.warning("speaker adaptation failed: %s", exc)
                return None
        return out

    def cancel(self) -> None:
        """Stop a running estimate (its result is dropped)."""
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.kill()
            self._proc.wait()
            self._proc = None

    def close(self) -> None:
        """Cancel and delete the working directory."""
        self.cancel()
        self._tmp.cleanup()


def shrink_mllr(path: Path, weight: float) -> None:
    """Move an MLLR file's transforms towards the identity: A ← I + w (A − I), b ← w b.

    A transform estimated from a few seconds of speech over-fits them; ``weight`` < 1 keeps
    part of the speaker-independent model (the file is rewritten in place).

    Raises:
        DeviceError: the file is not an MLLR file (classes, streams, then per stream its
            length, the matrix rows, the shift and the variance scale).
    """
    try:
        values = [float(v) for v in path.read_text(encoding="utf-8").split()]
        n_class, n_stream = int(values[0]), int(values[1])
        k = 2
        out = [f"{n_class}", f"{n_stream}"]
        for _ in range(n_class * n_stream):
            n = int(values[k])
            a = np.array(values[k + 1 : k + 1 + n * n]).reshape(n, n)
            b = np.array(values[k + 1 + n * n : k + 1 + n * n + n])
            scale = values[k + 1 + n * n + n : k + 1 + n * n + 2 * n]
            if len(scale) != n:
                raise ValueError("short file")
            k += 1 + n * n + 2 * n
            a = np.eye(n) + weight * (a - np.eye(n))
            out.append(f"{n}")
            out.extend(" ".join(f"{v:.6f}" for v in row) for row in a)
            out.append(" ".join(f"{v:.6f}" for v in weight * b))
            out.append(" ".join(f"{v:.6f}" for v in scale))
    except (ValueError, IndexError) as exc:
        raise DeviceError(f"{path}: not an MLLR file ({exc})") from exc
    path.write_text("\n".join(out) + "\n", encoding="utf-8")


def _quote(arg: str) -> str:
    import shlex

    return shlex.quote(arg)


def _has_nan(path: Path) -> bool:
    text = path.read_text(encoding="utf-8", errors="replace").lower()
    return "nan" in text or "inf" in text
