"""A PCL ``.pcd`` reader and writer that keeps every field (``label`` included).

Open3D's reader drops fields it does not know, so interseg reads PCD itself: header v0.6/v0.7,
``DATA ascii``, ``binary`` and ``binary_compressed`` (LZF, fields stored one after another),
organized or not. Each field becomes one array of its declared type, shape ``(N,)`` (or
``(N, COUNT)`` for multi-count fields).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bus.errors import InputError

_TYPES = {
    ("I", 1): np.int8, ("I", 2): np.int16, ("I", 4): np.int32, ("I", 8): np.int64,
    ("U", 1): np.uint8, ("U", 2): np.uint16, ("U", 4): np.uint32, ("U", 8): np.uint64,
    ("F", 4): np.float32, ("F", 8): np.float64,
}  # fmt: skip


@dataclass
class PcdCloud:
    """The content of a PCD file.

    Attributes:
        fields: field name → (N,) or (N, COUNT) array of the declared type.
        width: WIDTH (columns for organized clouds).
        height: HEIGHT (rows; 1 when unorganized).
        viewpoint: the 7 VIEWPOINT numbers (tx ty tz qw qx qy qz).
    """

    fields: dict[str, np.ndarray]
    width: int
    height: int
    viewpoint: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    path: str = ""
    data_kind: str = ""
    extra: dict[str, str] = field(default_factory=dict)

    @property
    def organized(self) -> bool:
        """Whether the cloud is an image grid (HEIGHT > 1)."""
        return self.height > 1

    @property
    def n_points(self) -> int:
        """Number of points."""
        return self.width * self.height

    def xyz(self) -> np.ndarray:
        """(N, 3) float64 x, y, z; NaN for invalid points."""
        for name in ("x", "y", "z"):
            if name not in self.fields:
                raise InputError(f"{self.path}: PCD has no {name!r} field")
        return np.stack([self.fields[n].astype(np.float64) for n in ("x", "y", "z")], axis=1)

    def rgb(self) -> np.ndarray | None:
        """(N, 3) uint8 colours from an ``rgb``/``rgba`` field, or None when there is none."""
        name = "rgba" if "rgba" in self.fields else "rgb" if "rgb" in self.fields else None
        if name is None:
            return None
        raw = self.fields[name]
        packed = raw.view(np.uint32) if raw.dtype.itemsize == 4 else raw.astype(np.uint32)
        packed = packed.reshape(-1)
        return np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1).astype(
            np.uint8
        )


def _fail(path: Path, problem: str) -> InputError:
    return InputError(f"{path}: {problem}")


@dataclass(frozen=True)
class _Layout:
    """What a PCD header says of the data after it."""

    names: list[str]
    dtypes: list[np.dtype]
    counts: list[int]
    width: int
    height: int
    n: int
    viewpoint: tuple[float, ...]
    kind: str


def read_pcd(path: str | Path) -> PcdCloud:
    """Read a PCD file, keeping every field.

    Raises:
        InputError: the file is missing or malformed; the message names the file and problem.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise _fail(path, f"cannot read: {exc.strerror or exc}") from exc
    header, pos = _read_header(raw, path)
    lay = _layout(header, path)
    body = raw[pos:]
    if lay.kind == "ascii":
        fields = _ascii_fields(body, lay, path)
    elif lay.kind == "binary":
        fields = _binary_fields(body, lay, path)
    elif lay.kind == "binary_compressed":
        fields = _compressed_fields(body, lay, path)
    else:
        raise _fail(path, f"unknown DATA kind {lay.kind!r}")
    return PcdCloud(
        fields, lay.width, lay.height, lay.viewpoint or PcdCloud.viewpoint, str(path), lay.kind
    )


def _read_header(raw: bytes, path: Path) -> tuple[dict[str, list[str]], int]:
    """The header's lines up to DATA (key upper-cased → its values) and where the data
    starts, in bytes."""
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise _fail(path, "header ends before a DATA line")
        line = raw[pos:end].decode("ascii", "replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            return header, pos


def _layout(header: dict[str, list[str]], path: Path) -> _Layout:
    """The fields, their types and counts, the size and the data kind a header gives."""
    for needed in ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "DATA"):
        if needed not in header:
            raise _fail(path, f"header lacks {needed}")
    names = header["FIELDS"]
    try:
        sizes = [int(s) for s in header["SIZE"]]
        counts = [int(c) for c in header.get("COUNT", ["1"] * len(names))]
        width, height = int(header["WIDTH"][0]), int(header["HEIGHT"][0])
        n = int(header.get("POINTS", [str(width * height)])[0])
        viewpoint = tuple(float(v) for v in header.get("VIEWPOINT", []))
    except (ValueError, IndexError) as exc:
        raise _fail(path, f"bad number in header: {exc}") from exc
    types = header["TYPE"]
    if not (len(names) == len(sizes) == len(types) == len(counts)):
        raise _fail(path, "FIELDS, SIZE, TYPE and COUNT have different lengths")
    if n != width * height:
        raise _fail(path, f"POINTS {n} is not WIDTH*HEIGHT {width}*{height}")
    dtypes = []
    for name, t, s in zip(names, types, sizes, strict=True):
        if (t.upper(), s) not in _TYPES:
            raise _fail(path, f"field {name!r} has unsupported TYPE {t} SIZE {s}")
        dtypes.append(np.dtype(_TYPES[(t.upper(), s)]))
    kind = header["DATA"][0].lower()
    return _Layout(names, dtypes, counts, width, height, n, viewpoint, kind)


def _ascii_fields(body: bytes, lay: _Layout, path: Path) -> dict[str, np.ndarray]:
    """``DATA ascii``: whitespace-separated values, one point a line."""
    n = lay.n
    rows = body.decode("ascii", "replace").split()
    total = sum(lay.counts)
    if len(rows) < n * total:
        raise _fail(path, f"ascii data holds {len(rows)} values, {n * total} expected")
    table = np.array(rows[: n * total], dtype=object).reshape(n, total)
    fields: dict[str, np.ndarray] = {}
    col = 0
    for name, dt, c in zip(lay.names, lay.dtypes, lay.counts, strict=True):
        vals = table[:, col : col + c]
        if dt.kind == "f":
            arr = vals.astype(np.float64).astype(dt)
        else:
            arr = vals.astype(np.float64).astype(np.int64).astype(dt)
        fields[name] = arr[:, 0] if c == 1 else arr
        col += c
    return fields


def _binary_fields(body: bytes, lay: _Layout, path: Path) -> dict[str, np.ndarray]:
    """``DATA binary``: one packed record per point."""
    n = lay.n
    rec = np.dtype(
        [(f"f{i}", dt, (c,)) for i, (dt, c) in enumerate(zip(lay.dtypes, lay.counts, strict=True))]
    )
    if len(body) < n * rec.itemsize:
        raise _fail(path, f"binary data is {len(body)} bytes, {n * rec.itemsize} expected")
    table = np.frombuffer(body[: n * rec.itemsize], dtype=rec)
    fields: dict[str, np.ndarray] = {}
    for i, (name, c) in enumerate(zip(lay.names, lay.counts, strict=True)):
        arr = table[f"f{i}"].copy()
        fields[name] = arr[:, 0] if c == 1 else arr
    return fields


def _compressed_fields(body: bytes, lay: _Layout, path: Path) -> dict[str, np.ndarray]:
    """``DATA binary_compressed``: sizes, then one LZF block holding the fields one after
    another."""
    n = lay.n
    if len(body) < 8:
        raise _fail(path, "binary_compressed data lacks its size header")
    csize, usize = struct.unpack_from("<II", body)
    if len(body) < 8 + csize:
        raise _fail(path, f"compressed block of {csize} bytes is truncated")
    data = _lzf_decompress(body[8 : 8 + csize], usize, path)
    fields: dict[str, np.ndarray] = {}
    off = 0
    for name, dt, c in zip(lay.names, lay.dtypes, lay.counts, strict=True):
        nbytes = n * c * dt.itemsize
        if off + nbytes > len(data):
            raise _fail(path, f"field {name!r} runs past the decompressed data")
        arr = np.frombuffer(data[off : off + nbytes], dtype=dt).reshape(n, c).copy()
        fields[name] = arr[:, 0] if c == 1 else arr
        off += nbytes
    return fields


def _lzf_decompress(data: bytes, size: int, path: Path) -> bytes:
    try:
        import lzf
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise _fail(path, "binary_compressed PCD needs the python-lzf package") from exc
    try:
        out = lzf.decompress(data, size)
    except Exception as exc:
        raise _fail(path, f"LZF decompression failed: {exc}") from exc
    if out is None or len(out) != size:
        raise _fail(path, "LZF data does not decompress to its declared size")
    return bytes(out)


def write_pcd(
    path: str | Path,
    fields: dict[str, np.ndarray],
    width: int | None = None,
    height: int = 1,
    data: str = "binary_compressed",
) -> None:
    """Write ``fields`` (each (N,) array) as a PCD v0.7 file of ``data`` kind."""
    path = Path(path)
    names = list(fields)
    arrays = [np.asarray(fields[k]) for k in names]
    n = len(arrays[0])
    width = n // height if width is None else width
    if width * height != n:
        raise ValueError(f"width {width} * height {height} != {n} points")
    codes = {"i": "I", "u": "U", "f": "F"}
    head = [
        "# .PCD v0.7 - Point Cloud Data file format",
        "VERSION 0.7",
        "FIELDS " + " ".join(names),
        "SIZE " + " ".join(str(a.dtype.itemsize) for a in arrays),
        "TYPE " + " ".join(codes[a.dtype.kind] for a in arrays),
        "COUNT " + " ".join("1" for _ in arrays),
        f"WIDTH {width}",
        f"HEIGHT {height}",
        "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {n}",
        f"DATA {data}",
    ]
    out = ("\n".join(head) + "\n").encode()
    if data == "ascii":
        cols = [a.astype(np.float64) if a.dtype.kind == "f" else a for a in arrays]
        lines = [
            " ".join(repr(float(c[i])) if c.dtype.kind == "f" else str(int(c[i])) for c in cols)
            for i in range(n)
        ]
        out += ("\n".join(lines) + "\n").encode()
    elif data == "binary":
        rec = np.empty(n, dtype=[(k, a.dtype) for k, a in zip(names, arrays, strict=True)])
        for k, a in zip(names, arrays, strict=True):
            rec[k] = a
        out += rec.tobytes()
    elif data == "binary_compressed":
        import lzf

        blob = b"".join(np.ascontiguousarray(a).tobytes() for a in arrays)
        comp = lzf.compress(blob) or blob
        out += struct.pack("<II", len(comp), len(blob)) + comp
    else:
        raise ValueError(f"unknown DATA kind {data!r}")
    path.write_bytes(out)
