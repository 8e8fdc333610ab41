"""What the commands share: the bus options (endpoints, zenoh config, robot name), argparse
types that refuse out-of-range values naming the flag, and checks of output paths made before
any work is done."""

from __future__ import annotations

import argparse
import errno
import math
import os
import re
import signal
import threading
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from bus.errors import InputError
from bus.keys import DEFAULT_ROBOT, Node, key
from bus.wording import counted

if TYPE_CHECKING:
    from behaviours.viewer import ViewerServer, ViewerState
    from bus.session import BusConfig

# a zenoh endpoint: <protocol>/<address>[?<metadata>][#<config>]
_ENDPOINT = re.compile(r"^[a-z][a-z0-9-]*/\S.*$")


def add_bus_args(p: argparse.ArgumentParser) -> None:
    """Add ``--connect``, ``--listen``, ``--zenoh-config``, ``--robot``, ``--scouting``."""
    from bus.session import DEFAULT_RENDEZVOUS  # zenoh: only the commands on the bus need it

    g = p.add_argument_group("bus")
    g.add_argument(
        "--connect",
        action="append",
        default=[],
        type=endpoint,
        metavar="ENDPOINT",
        help="zenoh endpoint to connect to, e.g. tcp/10.0.0.2:7447 (repeatable; default: "
        "none, the loopback --rendezvous)",
    )
    g.add_argument(
        "--listen",
        action="append",
        default=[],
        type=endpoint,
        metavar="ENDPOINT",
        help="zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable; default: none)",
    )
    g.add_argument(
        "--zenoh-config",
        type=path_arg,
        metavar="FILE",
        help="zenoh JSON5 config file (default: none, zenoh's defaults)",
    )
    g.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        type=robot_name,
        help="robot name in the key expressions: letters, digits, '_', '-' (default: %(default)s)",
    )
    g.add_argument(
        "--scouting", action="store_true", help="enable multicast scouting (default: off)"
    )
    g.add_argument(
        "--rendezvous",
        default=DEFAULT_RENDEZVOUS,
        type=endpoint,
        help="loopback meeting point when no endpoint is given (default: %(default)s)",
    )


# ----------------------------------------------------------------------------- argparse types
# Each raises ArgumentTypeError, which argparse prints as "argument --FLAG: <message>" with
# the usage, exit code 2.


def robot_name(text: str) -> str:
    """``--robot``: one segment of a key expression."""
    try:
        key(Node.TREE, "alive", text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    return text


def endpoint(text: str) -> str:
    """``--connect`` / ``--listen``: a zenoh endpoint ``<protocol>/<address>``."""
    if not _ENDPOINT.match(text):
        raise argparse.ArgumentTypeError(
            f"a zenoh endpoint is <protocol>/<address>, e.g. tcp/10.0.0.2:7447; got {text!r}"
        )
    proto, _, address = text.partition("/")
    if proto in ("tcp", "udp", "tls", "quic") and ":" in address:
        tail = address.rsplit(":", 1)[1].split("#", 1)[0]
        if not (tail.isdigit() and 1 <= int(tail) <= 65535):
            raise argparse.ArgumentTypeError(
                f"the port of a {proto} endpoint is 1-65535, got {tail!r} in {text!r}"
            )
    return text


def port(text: str) -> int:
    """A TCP port, 1–65535."""
    value = _int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a TCP port is 1-65535, got {value}")
    return value


def nonnegative_int(text: str) -> int:
    """A whole number ≥ 0 (a budget: pushes, questions)."""
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 0, got {value}")
    return value


def positive_seconds(text: str) -> float:
    """A duration, seconds: finite and > 0 (NaN or infinity would mean no limit)."""
    value = _float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return value


def nonnegative_seconds(text: str) -> float:
    """A duration, seconds: finite and ≥ 0."""
    value = _float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds ≥ 0, got {text}")
    return value


def intrinsics_text(text: str) -> str:
    """``--intrinsics fx,fy,cx,cy``: pinhole intrinsics in pixels, finite, focal lengths > 0
    and the principal point ≥ 0; returns the text (``hw.replay.Intrinsics.parse`` reads it)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"must be fx,fy,cx,cy (4 numbers, pixels), got {text!r}")
    fx, fy, cx, cy = values
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"fx,fy,cx,cy must be finite, got {text!r}")
    if fx <= 0 or fy <= 0 or cx < 0 or cy < 0:
        raise argparse.ArgumentTypeError(
            f"focal lengths fx, fy must be > 0 and the principal point cx, cy ≥ 0, got {text!r}"
        )
    return text


def whole(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: a whole number in [``low``, ``high``] (``None``: no upper bound)."""

    def parse(text: str) -> int:
        value = _int(text)
        if value < low or (high is not None and value > high):
            where = f"≥ {low}" if high is None else f"{low}-{high}"
            raise argparse.ArgumentTypeError(f"must be a whole number {where}, got {value}")
        return value

    parse.__name__ = f"whole number ≥ {low}"
    return parse


def number(
    low: float, high: float, *, low_open: bool = False, unit: str = ""
) -> Callable[[str], float]:
    """An argparse type: a finite number in [``low``, ``high``] (``(low, high]`` with
    ``low_open``); ``unit`` is named in the message."""

    def parse(text: str) -> float:
        value = _float(text)
        above = value > low if low_open else value >= low
        if not (math.isfinite(value) and above and value <= high):
            interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
            what = f"{unit} " if unit else ""
            raise argparse.ArgumentTypeError(f"must be {what}in {interval}, got {text}")
        return value

    parse.__name__ = "number"
    return parse


#: ``--seed``: numpy's seed range.
seed = whole(0, 2**32 - 1)


def path_arg(text: str) -> Path:
    """A file or folder flag: not empty (``""`` would mean the current folder)."""
    return Path(path_text(text))


def existing_file(text: str) -> Path:
    """An input file flag (a scene, a config): the file exists."""
    path = path_arg(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a folder, not a file")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    return path


def add_config_arg(p: argparse.ArgumentParser, reads: str) -> None:
    """Add ``--config FILE``: the application's YAML configuration (docs/config.md), checked
    before any work; ``reads`` says which of its sections the command takes."""
    p.add_argument(
        "--config",
        type=existing_file,
        metavar="FILE",
        help=f"the application's YAML configuration (docs/config.md): {reads} "
        "(default: the built-in defaults)",
    )


def existing_dir(text: str) -> Path:
    """An input folder flag (models, scenes): the folder exists."""
    path = path_arg(text)
    if not path.is_dir():
        why = "is not a folder" if path.exists() else "no such folder"
        raise argparse.ArgumentTypeError(f"{text}: {why}")
    return path


def existing_path(text: str) -> Path:
    """An input flag that takes a file or a folder (a recording, a run): it exists."""
    path = path_arg(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file or folder")
    return path


def path_text(text: str) -> str:
    """:func:`path_arg` for a command that keeps the path as text."""
    if not text.strip() or "\0" in text:
        raise argparse.ArgumentTypeError(f"must be a file or folder path, got {text!r}")
    return text


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


# ----------------------------------------------------------------------------- output paths


def output_dir(path: Path, flag: str) -> Path:
    """Create the output folder ``path`` of option ``flag`` now, before the command's work.

    Raises:
        InputError: naming the flag and the folder: it is a file, cannot be made, or is not
            writable.
    """
    if path.exists() and not path.is_dir():
        raise InputError(f"{flag} {path}: exists and is not a folder")
    _make_folder(path, flag, path)
    return path


def run_folder_free(path: Path, flag: str) -> Path:
    """Check, before the command's work, that no other run is writing the run folder ``path``
    of option ``flag`` (the recorder locks it for the run itself).

    Raises:
        InputError: naming the flag: another run holds the folder (its pid), or it cannot be
            locked.
    """
    from behaviours.recorder import RunFolderLock

    try:
        RunFolderLock(path).release()
    except InputError as exc:
        raise InputError(f"{flag} {exc}") from None
    return path


def output_file(path: Path, flag: str, make_folder: bool = True) -> Path:
    """Check that the output file ``path`` of option ``flag`` can be written (its folder is
    made now, or must exist unless ``make_folder``), before the command's work.

    Raises:
        InputError: naming the flag and the file: it is a folder, or its folder cannot be made
            or is not writable.
    """
    if path.is_dir():
        raise InputError(f"{flag} {path}: is a folder, not a file")
    if not make_folder and not path.parent.is_dir():
        why = "is not a folder" if path.parent.exists() else "no such folder"
        raise InputError(f"{flag} {path}: {path.parent} {why}")
    _make_folder(path.parent, flag, path)
    _try_write(path, flag)
    return path


def _try_write(path: Path, flag: str) -> None:
    """Open ``path`` for appending (nothing written) and remove it again if this made it: a
    folder's permission bits do not tell (root, read-only mounts, /proc)."""
    existed = path.exists()
    try:
        with path.open("a"):
            pass
    except OSError as exc:
        raise InputError(f"{flag} {path}: cannot be written: {exc.strerror or exc}") from exc
    if not existed:
        path.unlink(missing_ok=True)


def _make_folder(folder: Path, flag: str, shown: Path) -> None:
    where = "the folder" if folder == shown else f"its folder {folder}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{flag} {shown}: cannot create {where}: {exc.strerror or exc}") from exc
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {shown}: {where} is not writable")


def bus_config(args: argparse.Namespace) -> BusConfig:
    """The BusConfig the bus options describe; a ``--zenoh-config`` file zenoh cannot read
    is refused here, naming the flag."""
    from bus.errors import ConfigError
    from bus.session import BusConfig, zenoh_config

    cfg = BusConfig(
        connect=tuple(args.connect),
        listen=tuple(args.listen),
        config_file=None if args.zenoh_config is None else str(args.zenoh_config),
        robot=args.robot,
        scouting=bool(args.scouting),
        rendezvous=args.rendezvous,
    )
    if cfg.config_file is not None:
        try:
            zenoh_config(cfg, list(cfg.connect), list(cfg.listen))
        except ConfigError as exc:
            raise InputError(f"--zenoh-config {exc}") from exc
    return cfg


def wait_for_interrupt() -> None:
    """Block until Ctrl-C or SIGTERM."""
    done = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        done.set()

    old_int = signal.signal(signal.SIGINT, on_signal)
    old_term = signal.signal(signal.SIGTERM, on_signal)
    try:
        while not done.wait(0.5):
            pass
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)


def serve_viewer(view: ViewerState, port_: int, flag: str) -> ViewerServer:
    """A :class:`behaviours.viewer.ViewerServer` on ``port_``.

    Raises:
        InputError: naming ``flag``: the port is in use or cannot be bound.
    """
    from behaviours.viewer import ViewerServer

    try:
        return ViewerServer(view, port_)
    except OSError as exc:
        why = (
            "is in use (another viewer?); give another port"
            if exc.errno == errno.EADDRINUSE
            else (f"cannot be served: {exc.strerror or exc}")
        )
        raise InputError(f"{flag} {port_}: port {port_} on 127.0.0.1 {why}") from None


def pushes_words(pushes: int, attempts: int | None, made: int | None = None) -> str:
    """``4 pushes (1 more moved nothing; 6 attempts)``: the pushes that moved something, then
    those the hand made that moved nothing (``made``: pushes made) and the attempts, when
    there were more."""
    out = counted(pushes, "push")
    notes = []
    if made is not None and made > pushes:
        notes.append(f"{made - pushes} more moved nothing")
    if attempts is not None and attempts != (pushes if made is None else max(made, pushes)):
        notes.append(counted(attempts, "attempt"))
    return out + (f" ({'; '.join(notes)})" if notes else "")
