"""A versioned binary codec for dataclass messages carrying numpy arrays.

Wire format (all integers little-endian)::

    b"ISGB" | u16 codec version | u32 header length | header (UTF-8 JSON) | array bytes

The header is ``{"t": type name, "v": message version, "d": body, "a": [[dtype, shape,
offset, nbytes], ...]}``. In the body an array is ``{"$nd": i}`` (its dtype string keeps the
byte order, e.g. ``"<f4"``), bytes are ``{"$b": i}`` and a nested message is
``{"$m": name, "v": version, "f": {...}}``. No pickle: decoding only builds registered
dataclasses, and checks every field against its annotation. Before anything is built the
header's size, its nesting depth, its integers and every declared array are checked against
the bounds below, so a malformed payload raises :class:`~bus.errors.CodecError`, naming what
was wrong, and nothing else (an error raised by a message's own validation is wrapped too).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import re
import reprlib
import struct
import types
import typing
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from bus.errors import CodecError

MAGIC = b"ISGB"
CODEC_VERSION = 1
_PREFIX = struct.Struct("<4sHI")
#: Longest header, bytes: the largest legitimate one, a scene of a ``sim/reset`` at its
#: 1 MB limit, takes about 1 MB (12 MB at worst, every character ``\u``-escaped); a longer
#: one only costs the decoder memory (JSON takes ~10 times its text).
MAX_HEADER_BYTES = 16 * 1024 * 1024
#: Deepest nesting of arrays and objects in a header: real messages nest under 12 (a tree
#: snapshot's blackboard); the bound keeps decoding well inside Python's recursion limit.
MAX_NESTING = 64
#: Most arrays one payload may declare: far more than any message carries (a segmentation's
#: few per segment), few enough to decode in ~0.1 s.
MAX_ARRAYS = 65536
#: Most dimensions of an array (numpy 1.x's own limit).
MAX_NDIM = 32
#: Longest side of an array, elements (int32's largest: what image and point-cloud
#: libraries index with); only a zero-size array could declare a longer one.
MAX_DIM = 2**31 - 1
#: Integers in a header must fit 64 bits, signed or unsigned (``np.int64`` / ``np.uint64``).
MIN_INT = -(2**63)
MAX_INT = 2**64 - 1
# dtype strings as encode writes them (``dtype.str``): bool, numbers, bytes, text, void and
# datetimes, no structured, sub-array or object dtypes
_DTYPE = re.compile(r"^[<>|=]?(?:[biufc?]\d{0,2}|[SUV]\d{1,10}|[mM]8(?:\[\w{1,6}\])?)$")
# bytes.translate tables: brackets of either kind as "[" / "]", everything else but quotes
# deleted; digits as "0", everything else as " "
_BRACKETS = bytes.maketrans(b"{}", b"[]")
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b'[]{}"')
_DIGITS = bytes.maketrans(bytes(range(48, 58)), b"0" * 10)
# what an error message shows of a received value: a few items of a few levels
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring = 3, 6, 4, 40

T = TypeVar("T")

_REGISTRY: dict[str, tuple[type[Any], int]] = {}
_HINTS: dict[type[Any], dict[str, Any]] = {}


def message(version: int = 1) -> Callable[[type[T]], type[T]]:
    """Register a dataclass as a bus message with a version number.

    Args:
        version: bumped whenever a field changes meaning; a peer with another version is
            refused with a clear error.
    """

    def wrap(cls: type[T]) -> type[T]:
        if not dataclasses.is_dataclass(cls):
            raise TypeError(f"{cls.__name__} must be a dataclass to be a message")
        name = cls.__name__
        if name in _REGISTRY and _REGISTRY[name][0] is not cls:
            raise TypeError(f"message name {name!r} registered twice")
        _REGISTRY[name] = (cls, version)
        return cls

    return wrap


def registered() -> dict[str, int]:
    """Every registered message name and its version."""
    return {name: version for name, (_, version) in _REGISTRY.items()}


def _hints(cls: type[Any]) -> dict[str, Any]:
    hints = _HINTS.get(cls)
    if hints is None:
        hints = typing.get_type_hints(cls)
        _HINTS[cls] = hints
    return hints


# ----------------------------------------------------------------------------- encode


def encode(msg: Any) -> bytearray:
    """Encode a registered dataclass message to bytes.

    Raises:
        CodecError: the object is not a registered message or holds an unencodable value.
    """
    blobs: list[np.ndarray] = []
    arrays: list[list[Any]] = []
    offset = 0

    def add_blob(arr: np.ndarray) -> int:
        nonlocal offset
        if arr.dtype.hasobject or arr.dtype.fields is not None:
            raise CodecError(f"cannot encode array of dtype {arr.dtype}")
        data = np.ascontiguousarray(arr)
        arrays.append([data.dtype.str, list(data.shape), offset, data.nbytes])
        blobs.append(data)
        offset += data.nbytes
        return len(arrays) - 1

    def enc(value: Any) -> Any:
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, enum.Enum):
            return enc(value.value)
        if isinstance(value, (int, np.integer)):
            if not MIN_INT <= value <= MAX_INT:
                bits = int(value).bit_length()
                raise CodecError(f"cannot encode an integer of {bits} bits: at most 64")
            return int(value)
        if isinstance(value, (float, np.floating)):
            return float(value)
        if isinstance(value, np.ndarray):
            return {"$nd": add_blob(value)}
        if isinstance(value, (bytes, bytearray, memoryview)):
            return {"$b": add_blob(np.frombuffer(bytes(value), dtype=np.uint8))}
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            cls = type(value)
            if cls.__name__ not in _REGISTRY:
                raise CodecError(f"{cls.__name__} is not a registered message")
            return {
                "$m": cls.__name__,
                "v": _REGISTRY[cls.__name__][1],
                "f": {f.name: enc(getattr(value, f.name)) for f in dataclasses.fields(value)},
            }
        if isinstance(value, (list, tuple)):
            return [enc(v) for v in value]
        if isinstance(value, dict):
            out = {}
            for k, v in value.items():
                if not isinstance(k, str):
                    raise CodecError(f"dict keys must be str, got {type(k).__name__}")
                if k.startswith("$"):
                    raise CodecError(f"dict key {k!r} may not start with '$'")
                out[k] = enc(v)
            return out
        raise CodecError(f"cannot encode a value of type {type(value).__name__}")

    if not (dataclasses.is_dataclass(msg) and not isinstance(msg, type)):
        raise CodecError(f"only dataclass messages can be encoded, got {type(msg).__name__}")
    body = enc(msg)
    header = json.dumps(
        {"t": body["$m"], "v": body["v"], "d": body["f"], "a": arrays},
        separators=(",", ":"),
        allow_nan=True,
    ).encode()
    # one copy of each array, straight into the payload
    start = _PREFIX.size + len(header)
    out = bytearray(start + offset)
    _PREFIX.pack_into(out, 0, MAGIC, CODEC_VERSION, len(header))
    out[_PREFIX.size : start] = header
    view = np.frombuffer(out, dtype=np.uint8)
    pos = start
    for data in blobs:
        view[pos : pos + data.nbytes] = data.reshape(-1).view(np.uint8)
        pos += data.nbytes
    return out  # a bytearray: zenoh sends it without another copy


# ----------------------------------------------------------------------------- decode


def decode(payload: bytes | bytearray | memoryview, expected: type[T] | None = None) -> T:
    """Decode bytes made by :func:`encode`.

    Args:
        payload: the bytes.
        expected: when given, the message must be of this type.

    Raises:
        CodecError: the payload is malformed, out of the bounds above, of another version, or
            of an unexpected type; the message says what was wrong.
    """
    try:
        msg = _decode(bytes(payload))
    except CodecError:
        raise
    except RecursionError as exc:  # a backstop: MAX_NESTING keeps decoding far from it
        raise CodecError("payload nests too deep to decode") from exc
    except Exception as exc:  # a backstop: whatever else fails, the payload is malformed
        raise CodecError(f"malformed payload: {type(exc).__name__}: {_short(exc)}") from exc
    if expected is not None and not isinstance(msg, expected):
        raise CodecError(f"expected a {expected.__name__}, got a {type(msg).__name__}")
    return typing.cast(T, msg)


def _decode(data: bytes) -> Any:
    if len(data) < _PREFIX.size:
        raise CodecError(f"payload too short ({len(data)} bytes)")
    magic, version, header_len = _PREFIX.unpack_from(data)
    if magic != MAGIC:
        raise CodecError(f"not an interseg payload (magic {magic!r})")
    if version != CODEC_VERSION:
        raise CodecError(f"codec version {version}, this side speaks {CODEC_VERSION}")
    if header_len > MAX_HEADER_BYTES:
        raise CodecError(f"header length {header_len} exceeds the limit of {MAX_HEADER_BYTES}")
    if header_len > len(data) - _PREFIX.size:
        raise CodecError(f"header length {header_len} exceeds the payload")
    start = _PREFIX.size + header_len
    text = data[_PREFIX.size : start]
    _check_nesting(text)
    try:
        header = _loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CodecError(f"header is not valid JSON: {exc}") from exc
    if not isinstance(header, dict) or not {"t", "v", "d", "a"} <= set(header):
        raise CodecError("header lacks one of the fields t, v, d, a")
    blob = memoryview(data)[start:]
    arrays = _read_arrays(header["a"], blob)
    return _build(header["t"], header["v"], header["d"], arrays, "message")


def _check_nesting(text: bytes) -> None:
    """Refuse a header whose arrays and objects nest deeper than :data:`MAX_NESTING` before the
    JSON parser (which recurses once per level, on the C stack) sees it.

    Works on bytes with C-speed string methods: escaped backslashes and quotes are dropped, so
    the quotes left delimit the strings; of the rest only brackets are kept, and the strings
    with what they hold are dropped (first every ``""``: an empty string, or one string's end
    next to the next one's start); each pass then deletes the innermost pairs, one level.
    """
    if text.count(b"[") + text.count(b"{") <= MAX_NESTING:
        return  # cannot nest deeper than it has brackets
    unescaped = text.replace(b"\\\\", b"").replace(b'\\"', b"")
    quoted = unescaped.translate(_BRACKETS, _NOT_BRACKETS).replace(b'""', b"")
    brackets = b"".join(quoted.split(b'"')[::2])  # even pieces lie outside the strings
    too_deep = b"[" * (MAX_NESTING + 1)
    for _ in range(MAX_NESTING + 1):
        if not brackets:
            return
        if too_deep in brackets:
            break
        inner = brackets.replace(b"[]", b"")
        if inner == brackets:
            raise CodecError("header is not valid JSON: its brackets do not pair")
        brackets = inner
    raise CodecError(f"header nests deeper than {MAX_NESTING} levels")


def _loads(text: bytes) -> Any:
    """The header's JSON, its integers refused beyond 64 bits (checked one by one only when
    a run of 19 or more digits, a value that may not fit, appears in it)."""
    if b"0" * 19 in text.translate(_DIGITS):
        return json.loads(text.decode(), parse_int=_parse_int)
    return json.loads(text.decode())


def _parse_int(text: str) -> int:
    """A JSON integer, refused beyond 64 bits before Python builds it."""
    if len(text) > 21:  # a sign and 20 digits hold every 64-bit value
        raise CodecError(f"integer of {len(text)} digits does not fit 64 bits")
    value = int(text)
    if not MIN_INT <= value <= MAX_INT:
        raise CodecError(f"integer {value} does not fit 64 bits")
    return value


def _read_arrays(specs: Any, blob: memoryview) -> list[np.ndarray]:
    if not isinstance(specs, list):
        raise CodecError("array table is not a list")
    if len(specs) > MAX_ARRAYS:
        raise CodecError(f"{len(specs)} arrays declared, at most {MAX_ARRAYS} allowed")
    return [_read_array(i, spec, blob) for i, spec in enumerate(specs)]


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _read_array(i: int, spec: Any, blob: memoryview) -> np.ndarray:
    if not (isinstance(spec, list) and len(spec) == 4):
        raise CodecError(f"array {i}: spec is not [dtype, shape, offset, nbytes]: {_short(spec)}")
    dtype_s, shape, off, nbytes = spec
    if not (isinstance(dtype_s, str) and _DTYPE.match(dtype_s)):
        raise CodecError(f"array {i}: dtype {_short(dtype_s)} is not allowed")
    try:
        dtype = np.dtype(dtype_s)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CodecError(f"array {i}: dtype {dtype_s!r} is not a numpy dtype") from exc
    if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
        raise CodecError(f"array {i}: dtype {dtype} is not allowed")
    if dtype.itemsize == 0:
        raise CodecError(f"array {i}: dtype {dtype_s!r} has no size")
    if not (isinstance(shape, list) and len(shape) <= MAX_NDIM and all(map(_is_int, shape))):
        raise CodecError(f"array {i}: shape {_short(shape)} is not a list of ≤ {MAX_NDIM} ints")
    if not (_is_int(off) and _is_int(nbytes)):
        raise CodecError(f"array {i}: offset and size must be ints, got {_short([off, nbytes])}")
    if any(not 0 <= s <= MAX_DIM for s in shape) or off < 0 or nbytes < 0:
        raise CodecError(f"array {i}: shape {shape}, offset {off} or size {nbytes} out of range")
    if math.prod(shape) * dtype.itemsize != nbytes:  # exact: Python ints do not wrap
        raise CodecError(f"array {i}: shape {tuple(shape)} of {dtype} is not {nbytes} bytes")
    if off + nbytes > len(blob):
        raise CodecError(f"array {i}: {nbytes} bytes at {off} exceed the payload")
    arr = np.frombuffer(blob[off : off + nbytes], dtype=dtype).reshape(shape)
    if not dtype.isnative:
        return arr.astype(dtype.newbyteorder("="))
    return arr.copy()


def _build(name: Any, version: Any, fields: Any, arrays: list[np.ndarray], where: str) -> Any:
    if not isinstance(name, str) or name not in _REGISTRY:
        raise CodecError(f"{where}: unknown message type {_short(name)}")
    cls, want = _REGISTRY[name]
    if not _is_int(version) or version != want:
        raise CodecError(f"{where}: {name} version {_short(version)}, this side speaks {want}")
    if not isinstance(fields, dict):
        raise CodecError(f"{where}: {name} fields are not an object")
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name not in fields:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise CodecError(f"{where}: {name} lacks field {f.name!r}")
            continue
        kwargs[f.name] = _convert(fields[f.name], hints[f.name], arrays, f"{name}.{f.name}")
    extra = set(fields) - {f.name for f in dataclasses.fields(cls)}
    if extra:
        raise CodecError(f"{where}: {name} has unknown fields {_short(sorted(extra))}")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise CodecError(f"{where}: invalid {name}: {_short(exc, 300)}") from exc
    except Exception as exc:  # a message's validation is its module's code: wrap what it raises
        raise CodecError(f"{where}: invalid {name}: {type(exc).__name__}: {_short(exc)}") from exc


def _array_ref(value: Any, key: str, arrays: list[np.ndarray], where: str) -> np.ndarray:
    if not (isinstance(value, dict) and set(value) == {key} and _is_int(value[key])):
        raise CodecError(f"{where}: expected an array reference, got {_short(value)}")
    idx = value[key]
    if not 0 <= idx < len(arrays):
        raise CodecError(f"{where}: array index {idx} out of range")
    return arrays[idx]


def _short(value: Any, limit: int = 60) -> str:
    """``value`` for an error message: a short repr (an exception's text), cut to ``limit``."""
    text = str(value) if isinstance(value, BaseException) else _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _convert(value: Any, hint: Any, arrays: list[np.ndarray], where: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return _convert_any(value, arrays, where)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, arrays, where)
            except CodecError as exc:
                errors.append(str(exc))
        raise CodecError(errors[0] if len(errors) == 1 else f"{where}: no variant of {hint} fits")
    if hint is np.ndarray or origin is np.ndarray:
        return _array_ref(value, "$nd", arrays, where)
    if hint is bytes:
        return _array_ref(value, "$b", arrays, where).tobytes()
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except (TypeError, ValueError) as exc:
            raise CodecError(f"{where}: {_short(value)} is not a {hint.__name__}") from exc
    if hint is bool:
        if not isinstance(value, bool):
            raise CodecError(f"{where}: expected bool, got {_short(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CodecError(f"{where}: expected int, got {_short(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CodecError(f"{where}: expected float, got {_short(value)}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise CodecError(f"{where}: expected str, got {_short(value)}")
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not (isinstance(value, dict) and "$m" in value):
            raise CodecError(f"{where}: expected a {hint.__name__} message")
        msg = _build(value.get("$m"), value.get("v"), value.get("f"), arrays, where)
        if not isinstance(msg, hint):
            raise CodecError(f"{where}: expected {hint.__name__}, got {type(msg).__name__}")
        return msg
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise CodecError(f"{where}: expected a list, got {_short(value)}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise CodecError(f"{where}: expected {len(args)} items, got {len(value)}")
            return tuple(
                _convert(v, a, arrays, f"{where}[{i}]")
                for i, (v, a) in enumerate(zip(value, args, strict=True))
            )
        item = args[0] if args else Any
        items = [_convert(v, item, arrays, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise CodecError(f"{where}: expected an object, got {_short(value)}")
        item = args[1] if len(args) == 2 else Any
        return {str(k): _convert(v, item, arrays, f"{where}.{k}") for k, v in value.items()}
    raise CodecError(f"{where}: unsupported annotation {hint!r}")


def _convert_any(value: Any, arrays: list[np.ndarray], where: str) -> Any:
    if isinstance(value, dict):
        if "$nd" in value:
            return _array_ref(value, "$nd", arrays, where)
        if "$b" in value:
            return _array_ref(value, "$b", arrays, where).tobytes()
        if "$m" in value:
            return _build(value.get("$m"), value.get("v"), value.get("f"), arrays, where)
        return {k: _convert_any(v, arrays, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_convert_any(v, arrays, f"{where}[{i}]") for i, v in enumerate(value)]
    return value
