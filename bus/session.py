"""Opening zenoh sessions: peer mode on loopback, multicast scouting off by default.

Without ``connect`` or ``listen`` endpoints a session meets the others at one rendezvous
endpoint on loopback (``tcp/127.0.0.1:7447`` unless changed): the first process to come
listens there, the later ones listen on a free loopback port and connect to it; gossip then
links every pair. Peers that only connect to a loopback endpoint also listen on a free
loopback port, so the peers meeting there can reach each other. Multi-machine runs connect
through a zenoh router (or give every node a ``--listen`` endpoint), with ``--connect`` /
``--listen`` endpoints or a zenoh config file (JSON5), whose settings the flags override.
The mode is the config file's when it sets one (``client`` nodes behind a ``router``: the
TLS and access-control set-up of ``docs/zenoh/``, see ``docs/safety.md``), else ``peer``.
"""

from __future__ import annotations

import json
import logging
import re
import socket
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from bus.errors import ConfigError
from bus.keys import DEFAULT_ROBOT

log = logging.getLogger(__name__)

DEFAULT_RENDEZVOUS = "tcp/127.0.0.1:7447"
MODES = ("peer", "client", "router")


@dataclass(frozen=True)
class BusConfig:
    """How to open a session.

    Attributes:
        connect: endpoints to connect to, e.g. ``("tcp/10.0.0.2:7447",)``.
        listen: endpoints to listen on.
        config_file: a zenoh JSON5 config file; ``connect``/``listen``/``mode`` override it.
        robot: the ``<robot>`` segment of every key expression.
        scouting: enable multicast scouting (off by default: nothing leaves the machine).
        mode: zenoh mode, ``peer``, ``client`` or ``router``; ``None`` (default): the config
            file's, ``peer`` without one (a file's ``client`` mode is not turned into a peer
            that would open plain links to the other peers around its router).
        rendezvous: loopback endpoint used when neither connect nor listen is given.
    """

    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: str | None = None
    robot: str = DEFAULT_ROBOT
    scouting: bool = False
    mode: str | None = None
    rendezvous: str = DEFAULT_RENDEZVOUS
    extra: dict[str, str] = field(default_factory=dict)


def free_loopback_endpoint() -> str:
    """A ``tcp/127.0.0.1:<port>`` endpoint on a port that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"


def zenoh_config(cfg: BusConfig, connect: list[str], listen: list[str]) -> zenoh.Config:
    """The zenoh configuration of ``cfg``: its file (if any), its mode (``peer`` without a
    file), multicast scouting, the ``connect``/``listen`` endpoints and its extra keys.

    Raises:
        ConfigError: the file is missing or invalid, the mode unknown, or a setting refused.
    """
    if cfg.config_file:
        path = Path(cfg.config_file)
        if not path.is_file():
            raise ConfigError(f"{path}: zenoh config file not found")
        try:
            conf = zenoh.Config.from_file(str(path))
        except Exception as exc:
            raise ConfigError(f"{path}: invalid zenoh config: {zenoh_reason(exc)}") from exc
    else:
        conf = zenoh.Config()
    mode = cfg.mode if cfg.mode is not None else (None if cfg.config_file else "peer")
    if mode is not None and mode not in MODES:
        raise ConfigError(f"bus mode must be one of {', '.join(MODES)}, got {mode!r}")
    try:
        if mode is not None:
            conf.insert_json5("mode", json.dumps(mode))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(cfg.scouting))
        if connect or not cfg.config_file:
            conf.insert_json5("connect/endpoints", json.dumps(connect))
        if listen or not cfg.config_file:
            conf.insert_json5("listen/endpoints", json.dumps(listen))
        for key, value in cfg.extra.items():
            conf.insert_json5(key, value)
    except Exception as exc:
        raise ConfigError(f"invalid bus setting: {zenoh_reason(exc)}") from exc
    return conf


def open_session(cfg: BusConfig | None = None) -> zenoh.Session:
    """Open a zenoh session as ``cfg`` says (see the module docstring).

    Raises:
        ConfigError: an endpoint or the config file is invalid, or the session cannot open.
    """
    cfg = cfg or BusConfig()
    if (
        cfg.connect
        and not cfg.listen
        and not cfg.config_file
        and all(_is_loopback(ep) for ep in cfg.connect)
    ):
        # peers meeting at a loopback endpoint must also be reachable by each other
        return _open(zenoh_config(cfg, list(cfg.connect), ["tcp/127.0.0.1:0"]))
    if cfg.connect or cfg.listen or cfg.config_file:
        return _open(zenoh_config(cfg, list(cfg.connect), list(cfg.listen)))
    try:
        return _open(zenoh_config(cfg, [], [cfg.rendezvous]))
    except ConfigError:
        log.debug("rendezvous %s taken; connecting to it", cfg.rendezvous)
        return _open(zenoh_config(cfg, [cfg.rendezvous], ["tcp/127.0.0.1:0"]))


def linked(session: zenoh.Session) -> bool:
    """Whether ``session`` has a link to any other peer or router right now (a session whose
    ``connect`` endpoints nothing answers has none; zenoh keeps trying them)."""
    info = session.info
    return bool(list(info.peers_zid()) or list(info.routers_zid()))


def _is_loopback(endpoint: str) -> bool:
    host = endpoint.split("/", 1)[-1].rsplit(":", 1)[0].strip("[]")
    return host in ("127.0.0.1", "localhost", "::1")


def zenoh_reason(exc: BaseException) -> str:
    """What a zenoh error says, on one line, without the Rust source location zenoh appends
    (``… at /root/.cargo/…/lib.rs:1486.``): that path means nothing to the user."""
    text = " ".join(str(exc).split())
    text = re.sub(r"\s+at (?:/|[A-Za-z]:\\)\S+\.rs(?::\d+)*\.?", "", text).strip()
    # serde's debug print of its error, and the JSON5 parser's drawing of the line
    serde = re.search(
        r'Message \{ msg: "(.*?)", location: Some\(Location \{ line: (\d+), column: (\d+) \}\)',
        text,
    )
    if serde:
        return f"line {serde.group(2)}, column {serde.group(3)}: {serde.group(1)}"
    serde = re.search(r'Message \{ msg: "(.*?)", location: None \}', text)
    if serde:
        return serde.group(1)
    pest = re.search(r"--> (\d+):(\d+) .*?\| = (.+)$", text)
    if pest:
        return f"line {pest.group(1)}, column {pest.group(2)}: {pest.group(3)}"
    return text


def _open(conf: zenoh.Config) -> zenoh.Session:
    try:
        return zenoh.open(conf)
    except Exception as exc:
        text = zenoh_reason(exc)
        busy = re.search(r"listener bound to (\S+?):? \[", text)
        if busy and "Address already in use" in text:
            raise ConfigError(
                f"cannot listen on {busy.group(1)}: the address is in use (another node?)"
            ) from exc
        raise ConfigError(f"cannot open a zenoh session: {text}") from exc


def open_loopback_group(n: int, robot: str = DEFAULT_ROBOT) -> list[zenoh.Session]:
    """``n`` sessions linked on loopback through a private free port (tests, embedded runs)."""
    hub_ep = free_loopback_endpoint()
    hub = open_session(BusConfig(listen=(hub_ep,), robot=robot))
    others = [
        open_session(BusConfig(connect=(hub_ep,), listen=("tcp/127.0.0.1:0",), robot=robot))
        for _ in range(n - 1)
    ]
    return [hub, *others]
