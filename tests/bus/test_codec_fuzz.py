"""Seeded fuzzing of the codec: whatever arrives, decoding fails with CodecError and nothing else.

Every registered message type gets a valid sample (built from its annotations), and each
sample is broken in the ways a hostile or broken peer would break it: random bytes,
truncations, byte flips, huge or inconsistent declared arrays, wrong field types and
versions, deep nesting, huge integers, NaN and infinities, empty payloads. The cases go
through :func:`bus.codec.decode`, then through a live server and subscription on loopback.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import re
import struct
import time
import types
import typing
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

# every module that registers messages, so registered() holds them all
import bus.acts
import bus.dialog_msgs
import bus.manipulation_msgs
import bus.messages
import bus.perception_msgs  # noqa: F401
from bus.codec import CODEC_VERSION, MAGIC, decode, encode, registered
from bus.errors import CodecError, RemoteError
from bus.keys import Node, key
from bus.messages import Ack, CartesianMove, ErrorReply, Wrench
from bus.node import NodeHandle
from bus.rpc import Client, serve

SEED = 35
#: randomly drawn cases of each kind per message type (the fixed ones come on top)
RANDOM_CASES = 40
_PREFIX = struct.Struct("<4sHI")
_SHAPE_ERROR = re.compile(r"^(\w+) must have shape \(([^)]*)\)")
_DTYPE_ERROR = re.compile(r"^(\w+) must be (\w+), got")
#: optional fields a message needs one of, for the types whose rule is not a shape or dtype
_EXTRA: dict[str, dict[str, Any]] = {
    "PushRequest": {"target_points_world": np.full((2, 3), 0.5)},
}

# ----------------------------------------------------------------------------- samples


def _value(hint: Any, shape: tuple[int, ...], dtype: str) -> Any:
    """A plain valid value of annotation ``hint`` (arrays of ``shape`` and ``dtype``)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _value(next(a for a in args if a is not type(None)), shape, dtype)
    if hint is np.ndarray or origin is np.ndarray:
        return np.zeros(shape, dtype)
    if hint is bytes:
        return b"ab"
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return next(iter(hint))
    if hint is bool:
        return False
    if hint is int:
        return 1
    if hint is float:
        return 0.5
    if hint is str:
        return "x"
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return sample(hint)
    if origin is tuple and args and args[-1] is not Ellipsis:
        return tuple(_value(a, shape, dtype) for a in args)
    if origin in (list, tuple):
        return [_value(args[0], shape, dtype)] if args else []
    if origin is dict:
        return {"k": _value(args[1], shape, dtype)} if len(args) == 2 else {}
    return 1


def sample(cls: type[Any]) -> Any:
    """A valid instance of message class ``cls``: defaults where a field has one, plain values
    elsewhere; an array's shape and dtype are taken from what the message's own validation
    asks for (``check_array``'s "X must have shape (…)" / "X must be <dtype>")."""
    hints = typing.get_type_hints(cls)
    shapes: dict[str, tuple[int, ...]] = {}
    dtypes: dict[str, str] = {}
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    extra = _EXTRA.get(cls.__name__, {})
    for _ in range(4 * len(required) + 1):
        try:
            return cls(
                **{
                    n: _value(hints[n], shapes.get(n, (3,)), dtypes.get(n, "float64"))
                    for n in required
                },
                **extra,
            )
        except ValueError as exc:
            shape, dtype = _SHAPE_ERROR.match(str(exc)), _DTYPE_ERROR.match(str(exc))
            if shape and shape.group(1) in required:
                dims = [d.strip() for d in shape.group(2).split(",") if d.strip()]
                shapes[shape.group(1)] = tuple(2 if d == "*" else int(d) for d in dims)
            elif dtype and dtype.group(1) in required:
                dtypes[dtype.group(1)] = dtype.group(2)
            else:
                raise
    raise AssertionError(f"no valid sample of {cls.__name__} found")


def _classes() -> dict[str, type[Any]]:
    from bus.codec import _REGISTRY

    return {name: cls for name, (cls, _) in sorted(_REGISTRY.items())}


# ----------------------------------------------------------------------------- payloads


def _pack(header_text: str | bytes, blob: bytes = b"", version: int = CODEC_VERSION) -> bytes:
    raw = header_text.encode() if isinstance(header_text, str) else header_text
    return _PREFIX.pack(MAGIC, version, len(raw)) + raw + blob


def _split(payload: bytes) -> tuple[dict[str, Any], bytes]:
    _, _, n = _PREFIX.unpack_from(payload)
    start = _PREFIX.size + n
    header: dict[str, Any] = json.loads(payload[_PREFIX.size : start])
    return header, payload[start:]


def _with_raw(header: Any, raw: dict[str, str]) -> str:
    """``header`` as JSON text, each string ``"@<name>"`` in it replaced by ``raw[name]``
    (JSON that ``json.dumps`` cannot write: deep nesting, huge integers, bare tokens)."""
    text = json.dumps(header, separators=(",", ":"), allow_nan=True)
    for name, value in raw.items():
        text = text.replace(json.dumps(f"@{name}"), value)
    return text


def _odd_values(rng: np.random.Generator, names: list[str]) -> list[Any]:
    """JSON values that fit no field, or fit the wrong one."""
    other = names[int(rng.integers(len(names)))]
    return [
        None,
        True,
        0,
        -1,
        2**63,
        2**64,
        -(2**64) - 1,
        10**30,
        1.5,
        float("nan"),
        float("inf"),
        -float("inf"),
        "",
        "\ud800",
        "x" * 300,
        [],
        [1, "a", None],
        {},
        {"$nd": 0},
        {"$nd": -1},
        {"$nd": 10**6},
        {"$nd": True},
        {"$nd": "0"},
        {"$b": 0},
        {"$m": other, "v": 1, "f": {}},
        {"$m": other, "v": 99, "f": {}},
        {"$m": "NoSuchMessage", "v": 1, "f": {}},
        {"$m": other, "v": 1, "f": []},
        {"$m": [1]},
        {"$x": 1},
        {"$nd": 0, "$b": 0},
        "@huge_int",
        "@too_many_digits",
        "@deep_list",
        "@deep_object",
        "@NaN",
        "@Infinity",
        "@overflow_float",
    ]


def _raw_tokens(rng: np.random.Generator) -> dict[str, str]:
    depth = int(rng.choice([70, 200, 1200, 20_000]))
    return {
        "huge_int": "9" * int(rng.integers(21, 4000)),
        "too_many_digits": "1" * 5000,
        "deep_list": "[" * depth + "]" * depth,
        "deep_object": '{"a":' * depth + "1" + "}" * depth,
        "NaN": "NaN",
        "Infinity": "-Infinity",
        "overflow_float": "1e999",
    }


def _bad_array_specs(spec: list[Any]) -> list[Any]:
    """Array table entries that lie about their arrays."""
    dtype, shape, off, nbytes = spec
    big = [2**32, 2**32]
    itemsize = np.dtype(dtype).itemsize
    return [
        [dtype, [2**20, 2**20], off, 2**40 * itemsize],  # 8 TB, consistently declared
        [dtype, [2**16] * 3, off, 2**48 * itemsize],
        [dtype, big, off, 0],  # 2**64 elements: wraps to 0 in int64
        [dtype, [*big, 3], off, 0],
        [dtype, [2**40, 2**40], off, nbytes],
        [dtype, [10**30], off, nbytes],
        [dtype, ["@huge_int"], off, nbytes],
        [dtype, [2**31, 0], off, 0],
        [dtype, [2**62, 0], off, 0],
        [dtype, [-1, *shape], off, nbytes],
        [dtype, shape, -1, nbytes],
        [dtype, shape, off, 2**62],
        [dtype, shape, 2**62, nbytes],
        [dtype, shape, off, -nbytes - 1],
        [dtype, [1] * 40, off, 8],
        [dtype, "123", off, nbytes],
        [dtype, shape, str(off), nbytes],
        [dtype, shape, 1.5, nbytes],
        [dtype, shape, off, True],
        [dtype, [True, *shape], off, nbytes],
        ["|O", shape, off, nbytes],
        ["|V0", [10**9], off, 0],
        ["|S0", [2**40], off, 0],
        ["<U0", [5], off, 0],
        ["(2,)<f4", shape, off, nbytes],
        ["<f4,<i4", shape, off, nbytes],
        ["a", shape, off, nbytes],
        ["<f999", shape, off, nbytes],
        ["S99999999999999999999", shape, off, nbytes],
        [[["a", "<f4"]], shape, off, nbytes],
        [{"names": ["a"], "formats": ["<f4"]}, shape, off, nbytes],
        [None, shape, off, nbytes],
        {"dtype": dtype, "shape": shape, "off": off, "n": nbytes},
        [dtype, shape, off],
        [dtype, shape, off, nbytes, 0],
        "@deep_list",
    ]


def _paths(node: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every place in a JSON body a value can be swapped (dict values, list items)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*path, k)
            yield from _paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*path, i)
            yield from _paths(v, (*path, i))


def _replace(node: Any, path: tuple[Any, ...], value: Any) -> Any:
    node = json.loads(json.dumps(node))  # a deep copy
    target = node
    for step in path[:-1]:
        target = target[step]
    target[path[-1]] = value
    return node


def _header_cases(
    rng: np.random.Generator, payload: bytes, names: list[str]
) -> Iterator[tuple[str, bytes]]:
    header, blob = _split(payload)
    raw = _raw_tokens(rng)
    odd = _odd_values(rng, names)

    def pick(values: list[Any]) -> Any:
        return values[int(rng.integers(len(values)))]

    places = list(_paths(header["d"]))
    for _ in range(2 * RANDOM_CASES):
        if places:
            where = places[int(rng.integers(len(places)))]
            body = _replace(header["d"], where, pick(odd))
        else:
            body = {"no_such_field": pick(odd)}
        yield "wrong type", _pack(_with_raw({**header, "d": body}, raw), blob)
    for _ in range(3):
        extra = {**header["d"], "no_such_field": pick(odd)}
        yield "unknown field", _pack(_with_raw({**header, "d": extra}, raw), blob)
    if header["d"]:
        missing = dict(header["d"])
        missing.pop(next(iter(missing)))
        yield "missing field", _pack(_with_raw({**header, "d": missing}, raw), blob)
    for v in (0, 99, -1, "1", None, 1.0, True, [1], "@huge_int"):
        yield "wrong version", _pack(_with_raw({**header, "v": v}, raw), blob)
    for v in (2, 0, 65535):
        yield "wrong codec version", _pack(_with_raw(header, raw), blob, version=v)
    for t in (pick(names), "NoSuchMessage", "", None, 7, ["Wrench"], {"a": 1}):
        yield "wrong type name", _pack(_with_raw({**header, "t": t}, raw), blob)
    for drop in ("t", "v", "d", "a"):
        yield (
            "missing header key",
            _pack(_with_raw({k: v for k, v in header.items() if k != drop}, raw), blob),
        )
    not_objects: list[Any] = [None, [], "x", 1, "@deep_object", "@deep_list"]
    for d in not_objects:
        yield "body not an object", _pack(_with_raw({**header, "d": d}, raw), blob)
    not_tables: list[Any] = [None, {}, "x", 1, [[]], [None], "@deep_list"]
    for a in not_tables:
        yield "array table not a list", _pack(_with_raw({**header, "a": a}, raw), blob)
    if header["a"]:
        specs = _bad_array_specs(header["a"][0])
        for _ in range(RANDOM_CASES):
            table = [pick(specs), *header["a"][1:]]
            yield "bad array spec", _pack(_with_raw({**header, "a": table}, raw), blob)
        # the arrays' bytes as NaN / inf
        nan = np.full(len(blob) // 8, np.nan).tobytes() + b"\xff" * (len(blob) % 8)
        yield "NaN arrays", _pack(_with_raw(header, raw), nan)
        inf = np.full(len(blob) // 8, np.inf).tobytes() + b"\x00" * (len(blob) % 8)
        yield "inf arrays", _pack(_with_raw(header, raw), inf)
    for token in ("NaN", "Infinity", "overflow_float", "deep_list", "deep_object", "huge_int"):
        yield f"raw {token} body", _pack(_with_raw({**header, "d": f"@{token}"}, raw), blob)
    for top in ("[]", "null", '"x"', "1", raw["deep_list"], raw["deep_object"], "{}"):
        yield "header not an object", _pack(top, blob)


def _byte_cases(rng: np.random.Generator, payload: bytes) -> Iterator[tuple[str, bytes]]:
    n = len(payload)
    _, _, header_len = _PREFIX.unpack_from(payload)
    for _ in range(RANDOM_CASES // 2):
        yield "truncated", payload[: int(rng.integers(0, n))]
    for _ in range(2 * RANDOM_CASES):
        data = bytearray(payload)
        for _ in range(int(rng.integers(1, 9))):
            # half the flips in the prefix and header, where they change most
            end = _PREFIX.size + header_len if rng.random() < 0.5 else n
            data[int(rng.integers(0, end))] ^= int(rng.integers(1, 256))
        yield "byte flips", bytes(data)
    for length in (10**9, 2**32 - 1, header_len + 1, header_len - 1, 0):
        data = bytearray(payload)
        struct.pack_into("<I", data, 6, length)
        yield "header length", bytes(data)
    for _ in range(RANDOM_CASES // 4):
        yield "random bytes", rng.bytes(int(rng.integers(0, 300)))
        yield "random after the prefix", payload[:10] + rng.bytes(int(rng.integers(0, 300)))
    for junk in (b"", MAGIC, payload[:6], payload[:10], _pack(""), _pack(b"\xff\xfe")):
        yield "empty or short", junk
    yield "invalid UTF-8 header", _pack(b'{"t":"\xc3\x28"}')


def fuzz_cases(seed: int = SEED) -> Iterator[tuple[str, str, bytes]]:
    """``(message type, kind of damage, payload)`` for every registered type, seeded."""
    rng = np.random.default_rng(seed)
    classes = _classes()
    names = sorted(classes)
    for name, cls in classes.items():
        payload = bytes(encode(sample(cls)))
        for kind, data in (*_header_cases(rng, payload, names), *_byte_cases(rng, payload)):
            yield name, kind, data


# ----------------------------------------------------------------------------- tests


def test_every_registered_type_has_a_sample_that_round_trips() -> None:
    assert len(registered()) >= 30
    for name, cls in _classes().items():
        back = decode(encode(sample(cls)), cls)
        assert type(back) is cls, name


@pytest.mark.slow
def test_fuzzed_payloads_raise_codec_error_and_nothing_else() -> None:
    start = time.monotonic()
    outcomes: Counter[str] = Counter()
    escaped: list[str] = []
    kinds: set[str] = set()
    for name, kind, data in fuzz_cases():
        kinds.add(kind)
        try:
            decode(data)
        except CodecError as exc:
            # a named check caught it, not decode's backstop for the unforeseen
            assert str(exc) and not str(exc).startswith("malformed payload"), (name, kind, exc)
            outcomes["CodecError"] += 1
        except Exception as exc:  # the defect this test is about
            outcomes[type(exc).__name__] += 1
            escaped.append(f"{name} / {kind}: {type(exc).__name__}: {str(exc)[:100]}")
        else:
            outcomes["decoded"] += 1
    total = sum(outcomes.values())
    assert total >= 10_000, outcomes
    assert {"raw deep_list body", "bad array spec", "byte flips", "wrong version"} <= kinds
    assert not escaped, f"{len(escaped)} of {total} escaped: {outcomes}\n" + "\n".join(escaped[:20])
    # most damage is caught; some (a flipped bit in an array's bytes) still decodes
    assert outcomes["CodecError"] >= 0.8 * total, outcomes
    assert time.monotonic() - start < 30.0


def test_deep_nesting_and_huge_numbers_are_named() -> None:
    deep = "[" * 100_000 + "]" * 100_000
    with pytest.raises(CodecError, match="nest"):
        decode(_pack('{"t":"Empty","v":1,"d":{},"a":' + deep + "}"))
    header = '{"t":"TreeSnapshot","v":1,"d":{"tick":1,"data":{"x":' + "[" * 70 + "]" * 70 + "}}"
    with pytest.raises(CodecError, match="nest"):
        decode(_pack(header + ',"a":[]}'))
    with pytest.raises(CodecError, match="integer"):
        decode(_pack('{"t":"TreeSnapshot","v":1,"d":{"tick":' + "9" * 5000 + ',"data":{}},"a":[]}'))
    with pytest.raises(CodecError, match="integer"):
        decode(_pack('{"t":"TreeSnapshot","v":1,"d":{"tick":' + "9" * 30 + ',"data":{}},"a":[]}'))
    # a declared array whose element count wraps around in 64 bits
    spec = '[["<f8",[4294967296,4294967296],0,0]]'
    body = '{"tick":1,"data":{"x":{"$nd":0}}}'
    with pytest.raises(CodecError, match="array 0"):
        decode(_pack('{"t":"TreeSnapshot","v":1,"d":' + body + ',"a":' + spec + "}"))


def test_the_nesting_bound_is_exact_and_brackets_in_strings_do_not_count() -> None:
    from bus.codec import MAX_NESTING
    from bus.messages import TreeSnapshot

    def nested(levels: int) -> Any:
        value: Any = 1
        for _ in range(levels):
            value = [value]
        return value

    # the header holds the body (2 levels) holding data (1): 3 levels above "x"
    at_limit = TreeSnapshot(tick=1, data={"x": nested(MAX_NESTING - 3)})
    assert decode(encode(at_limit), TreeSnapshot).data["x"] == at_limit.data["x"]
    with pytest.raises(CodecError, match=f"deeper than {MAX_NESTING}"):
        decode(encode(TreeSnapshot(tick=1, data={"x": nested(MAX_NESTING - 2)})))
    tricky = ["[" * 500 + '"' + "{" * 200, "\\", '\\"[[[[', "]]}}" * 100, ""]
    snap = TreeSnapshot(tick=2, data={f"s{i}": text for i, text in enumerate(tricky)})
    assert list(decode(encode(snap), TreeSnapshot).data.values()) == tricky


def test_a_deep_but_legal_snapshot_still_decodes() -> None:
    from bus.messages import TreeSnapshot

    data: dict[str, Any] = {"leaf": [1, 2.5, "x", None]}
    for i in range(20):
        data = {f"level{i}": data, "list": [[{"a": [np.arange(3)]}]]}
    back = decode(encode(TreeSnapshot(tick=3, data=data)), TreeSnapshot)
    assert back.tick == 3 and "level19" in back.data


def _wait(pred: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def _cases_of(name: str, n: int) -> list[bytes]:
    return [data for t, _, data in fuzz_cases(SEED + 1) if t == name][:n]


@pytest.mark.slow
def test_fuzzed_requests_to_a_live_server_get_malformed_replies(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    moves = _cases_of("CartesianMove", 100)
    with serve(
        a, "interseg/twin/arm/move", lambda req: Ack(True, "moved"), CartesianMove
    ) as server:
        time.sleep(0.3)
        kinds: Counter[str] = Counter()
        for data in moves:
            replies = list(b.get("interseg/twin/arm/move", payload=data, timeout=5.0))
            assert len(replies) == 1
            reply = replies[0]
            if reply.err is not None:
                kinds[decode(reply.err.payload.to_bytes(), ErrorReply).kind] += 1
            else:
                kinds["served"] += 1
        assert set(kinds) <= {"malformed", "served"}, kinds
        assert kinds["malformed"] == server.errors >= 80, kinds
        # the service still answers, and still refuses a wrong message type
        assert Client(b, "interseg/twin/arm/move", Ack).call(sample(CartesianMove), 5.0).ok
        with pytest.raises(RemoteError, match="malformed"):
            Client(b, "interseg/twin/arm/move", Ack).call(Wrench.zero(), 5.0)


@pytest.mark.slow
def test_fuzzed_samples_are_counted_by_a_live_subscription(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    wrenches = _cases_of("Wrench", 100)
    valid = 0
    for data in wrenches:
        try:
            decode(data, Wrench)
            valid += 1
        except CodecError:
            pass
    got: list[Wrench] = []
    with NodeHandle(a, Node.FT) as ft, NodeHandle(b, Node.TREE) as tree:
        sub = tree.subscribe(Node.FT, "wrench", Wrench, got.append)
        pub = ft.publisher("wrench")
        time.sleep(0.3)
        for data in wrenches:
            a.put(key(Node.FT, "wrench"), data)
        assert _wait(lambda: sub.malformed == len(wrenches) - valid), (sub.malformed, valid)
        assert _wait(lambda: len(got) == valid) and sub.malformed >= 80
        # the subscriber still takes a valid reading
        pub.put(Wrench(np.ones(3), np.zeros(3), 1.0))
        assert _wait(lambda: len(got) == valid + 1)
        np.testing.assert_array_equal(got[-1].force_N, np.ones(3))
