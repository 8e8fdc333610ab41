"""The tree viewer: a page on 127.0.0.1 showing the tree, its blackboard, the current
segmentation, the dialog and the pushes — live (server-sent events) or from a recorded run
(a timeline to step and scrub).

* :class:`ViewerState` holds what the page shows: fed with tick records
  (:meth:`ViewerState.feed`, e.g. from the ``tree/snapshot`` subscription or straight from a
  :class:`behaviours.recorder.Recorder`), or loaded from a ``run.jsonl``.
* :class:`ViewerServer` serves ``index.html`` / ``app.js`` and the JSON API:
  ``/api/state`` (mode, tree structure, current state), ``/api/events`` (SSE: one ``data:``
  line per tick), ``/api/run`` (every tick record of a recorded run) and ``/files/…`` (the
  run's images).

What the page shows comes from a run file or from any peer publishing ``tree/snapshot``, so
it is treated as hostile: the page writes it only as text (``textContent``, never markup),
every response carries a Content-Security-Policy that allows no inline script and nothing
from elsewhere (:data:`CSP`), and a request whose ``Host`` header is not this server's
loopback address is refused (403), so a web page the browser visits cannot reach the viewer
through a name of its own that resolves to 127.0.0.1 (DNS rebinding).

The module holds the state, the server and their constants (the page's own files are in
``static/``): :class:`ViewerState`, :class:`ViewerServer`, :func:`allowed_hosts`,
:func:`json_bytes` and the header, type and image constants.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import re
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from behaviours.recorder import load_run

__all__ = [
    "CSP",
    "FILE_TYPES",
    "IMAGE_DATA_PREFIX",
    "PNG_MAGIC",
    "STATIC",
    "STATIC_TYPES",
    "ViewerServer",
    "ViewerState",
    "allowed_hosts",
    "json_bytes",
]

log = logging.getLogger(__name__)

STATIC = Path(__file__).resolve().parent / "static"

#: The page's script, styles, data and images come only from this server (images also as the
#: ``data:`` URLs of live snapshots); no inline script, no plug-ins, no framing, no forms.
CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)
#: The page's own files and their types.
STATIC_TYPES = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}
#: What ``/files/…`` serves from a run's folder: the recorder's images, nothing a browser
#: would run.
FILE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
#: How a live snapshot's inlined image must start (what :class:`Recorder` publishes).
IMAGE_DATA_PREFIX = "data:image/png;base64,"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: The names a live snapshot's images may have (the recorder's ``images/…png``).
_IMAGE_NAME = re.compile(r"^images/[A-Za-z0-9_.-]{1,80}\.png$")


class ViewerState:
    """The latest state of a tree (live) or a whole recorded run.

    Args:
        structure: the tree's nodes (``tree`` record); may come later with :meth:`feed_tree`.
        records: a recorded run's tick records (run mode).
        run_dir: the folder the run's images are in.
    """

    def __init__(
        self,
        structure: list[dict[str, Any]] | None = None,
        records: list[dict[str, Any]] | None = None,
        run_dir: Path | None = None,
    ) -> None:
        self.structure = structure or []
        self.records = records
        self.run_dir = run_dir
        self.mode = "run" if records is not None else "live"
        self.current: dict[str, Any] = {"tick": -1, "status": {}, "bb": {}, "image": ""}
        #: live: every tick record fed so far (what the page's timeline steps through)
        self.history: list[dict[str, Any]] = []
        #: live: the images snapshots carried, by name (served as ``/files/NAME``)
        self.images: dict[str, bytes] = {}
        self.seq = 0
        self._cond = threading.Condition()

    @classmethod
    def from_run(cls, path: Path) -> ViewerState:
        """A recorded run (``run.jsonl``)."""
        records = load_run(path)
        ticks = [r for r in records if r.get("kind") == "tick"]
        end = next((r for r in records if r.get("kind") == "end"), None)
        nodes = records[0].get("nodes")
        nodes = [n for n in nodes if isinstance(n, dict)] if isinstance(nodes, list) else []
        st = cls(nodes, ticks, path.parent)
        if end is not None:
            st.current["end"] = end
        return st

    def ticks(self) -> list[dict[str, Any]]:
        """The tick records the timeline holds: the recorded run's, or those fed so far."""
        with self._cond:
            return list(self.records if self.records is not None else self.history)

    def finish(self, path: Path) -> None:
        """The live run has ended and is recorded in ``path`` (``run.jsonl``): from now on the
        page shows it as a recorded run (the pages open switch to it)."""
        run = ViewerState.from_run(path)
        with self._cond:
            self.records = run.records
            self.structure = run.structure or self.structure
            self.run_dir = run.run_dir
            if "end" in run.current:
                self.current["end"] = run.current["end"]
            self.mode = "run"
            self.seq += 1
            self._cond.notify_all()

    def end_live(self, verdict: str) -> None:
        """The live run has ended without a run file here (its end record arrived on the bus,
        or it was not recorded): keep what was fed as the run, closed with ``verdict``."""
        with self._cond:
            if self.mode == "run":  # already a recorded run (its file, or an end before)
                return
            self.records = list(self.history)
            self.current["end"] = {"kind": "end", "verdict": verdict}
            self.mode = "run"
            self.seq += 1
            self._cond.notify_all()

    def image(self, name: str) -> bytes | None:
        """A live snapshot's image by name (``None``: none such)."""
        with self._cond:
            return self.images.get(name)

    def feed_tree(self, structure: list[dict[str, Any]]) -> None:
        """Set the tree's structure."""
        with self._cond:
            self.structure = structure
            self.seq += 1
            self._cond.notify_all()

    def feed(self, data: dict[str, Any]) -> None:
        """Merge one tick record into the live state: a recorder's tick dictionary, or a
        ``tree/snapshot``'s ``data`` (its ``json`` text is decoded, see
        :func:`behaviours.recorder.snapshot_data`).

        Fields of the wrong type are left out (a snapshot may come from any peer); an image
        is taken only as a PNG ``data:`` URL or a link into the run's folder.

        Raises:
            ValueError: ``data`` holds no tick dictionary.
        """
        raw = data.get("json")
        if isinstance(raw, str):
            try:
                data = json.loads(raw)
            except RecursionError:
                raise ValueError("a tick record nested too deeply") from None
        if not isinstance(data, dict):
            raise ValueError(f"a tick record is a JSON object, not {type(data).__name__}")
        if data.get("kind") == "end":  # the run's last publication: it is over
            verdict = data.get("verdict")
            self.end_live(verdict if isinstance(verdict, str) else "")
            return
        with self._cond:
            cur = self.current
            tick = data.get("tick")
            if isinstance(tick, int) and not isinstance(tick, bool):
                cur["tick"] = tick
            cur["t"] = _number(data.get("t"))
            cur["elapsed_s"] = _number(data.get("elapsed_s"))
            status = data.get("status", cur["status"])
            cur["status"] = status if isinstance(status, dict) else {}
            cur["tip"] = data.get("tip") if isinstance(data.get("tip"), int) else None
            bb = data.get("bb")
            cur["bb"] = {**cur["bb"], **(bb if isinstance(bb, dict) else {})}
            self._take_images(data.get("images_data"))
            image = data.get("image_data")
            links = data.get("links")
            links = links if isinstance(links, dict) else {}
            link = links.get("image")
            if isinstance(image, str) and image.startswith(IMAGE_DATA_PREFIX):
                cur["image"] = image
            elif (
                isinstance(link, str) and link and (self.run_dir is not None or link in self.images)
            ):
                cur["image"] = "/files/" + link
            # a heartbeat (nothing changed) updates the state shown, not the timeline, which
            # then holds the ticks the run file holds
            if isinstance(tick, int) and not isinstance(tick, bool) and not data.get("unchanged"):
                self.history.append(
                    {
                        "kind": "tick",
                        "tick": tick,
                        "t": cur["t"],
                        "elapsed_s": cur["elapsed_s"],
                        "force_N": _number(data.get("force_N")),
                        "status": cur["status"],
                        "tip": cur["tip"],
                        "bb": bb if isinstance(bb, dict) else {},
                        "links": links,
                    }
                )
            nodes = data.get("nodes")
            if isinstance(nodes, list) and all(isinstance(n, dict) for n in nodes):
                self.structure = nodes
            cur["received"] = time.time()
            self.seq += 1
            self._cond.notify_all()

    def _take_images(self, images: Any) -> None:
        """Keep the PNG data URLs of a snapshot's ``images_data`` ({name: URL}) by name."""
        if not isinstance(images, dict):
            return
        for name, url in images.items():
            if not (isinstance(name, str) and _IMAGE_NAME.match(name)):
                continue
            if isinstance(url, str) and url.startswith(IMAGE_DATA_PREFIX):
                try:
                    data = base64.b64decode(url[len(IMAGE_DATA_PREFIX) :], validate=True)
                except ValueError:
                    continue
                if data.startswith(PNG_MAGIC):
                    self.images[name] = data

    def snapshot(self) -> dict[str, Any]:
        """The current state as JSON-friendly data."""
        with self._cond:
            return {"seq": self.seq, **self.current}

    def wait(self, seq: int, timeout_s: float) -> int:
        """Block until the state is newer than ``seq`` (or ``timeout_s``); the new seq."""
        with self._cond:
            self._cond.wait_for(lambda: self.seq > seq, timeout=timeout_s)
            return self.seq


def _number(v: Any) -> float | None:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return float(v) if ok else None


def _finite(v: Any) -> Any:
    """``v`` with every NaN or infinity replaced by ``None`` (JSON has neither, and the page's
    ``JSON.parse`` refuses the ``NaN`` Python writes)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def json_bytes(data: Any) -> bytes:
    """``data`` as JSON the page can parse (non-finite numbers as ``null``)."""
    try:
        text = json.dumps(data, default=str, allow_nan=False)
    except ValueError:
        text = json.dumps(_finite(data), default=str, allow_nan=False)
    return text.encode()


class _Handler(BaseHTTPRequestHandler):
    server: _Server

    def log_message(self, format: str, *args: Any) -> None:
        log.debug("viewer: " + format, *args)

    def _headers(self, code: int, ctype: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Cache-Control", "no-store")
        self.send_header("Content-Security-Policy", CSP)
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")

    def _send(self, code: int, body: bytes, ctype: str) -> None:
        self._headers(code, ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def _json(self, data: Any) -> None:
        self._send(HTTPStatus.OK, json_bytes(data), "application/json")

    def do_GET(self) -> None:
        state = self.server.state
        path = self.path.split("?", 1)[0]
        try:
            host = (self.headers.get("Host") or "").strip().lower()
            if host not in self.server.hosts:
                log.warning("viewer: request for Host %r refused", host)
                self._send(HTTPStatus.FORBIDDEN, b"unexpected Host header", "text/plain")
            elif path in ("/", "/index.html"):
                self._static("index.html")
            elif path in ("/app.js", "/style.css"):
                self._static(path[1:])
            elif path == "/api/state":
                self._json(
                    {
                        "mode": state.mode,
                        "structure": state.structure,
                        "state": state.snapshot(),
                        "ticks": len(state.ticks()),
                    }
                )
            elif path == "/api/run":
                self._json(
                    {
                        "mode": state.mode,
                        "structure": state.structure,
                        "ticks": state.ticks(),
                        "end": state.current.get("end"),
                    }
                )
            elif path == "/api/events":
                self._events()
            elif path.startswith("/files/") and state.image(path[len("/files/") :]):
                self._send(HTTPStatus.OK, state.image(path[len("/files/") :]) or b"", "image/png")
            elif path.startswith("/files/") and state.run_dir is not None:
                self._file(state.run_dir, path[len("/files/") :])
            else:
                self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
        except (BrokenPipeError, ConnectionResetError):
            log.debug("viewer client went away")

    def _static(self, name: str) -> None:
        self._send(HTTPStatus.OK, (STATIC / name).read_bytes(), STATIC_TYPES[name])

    def _file(self, root: Path, rel: str) -> None:
        target = (root / rel).resolve()
        ctype = FILE_TYPES.get(target.suffix.lower())
        if ctype is None or root.resolve() not in target.parents or not target.is_file():
            self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
            return
        self._send(HTTPStatus.OK, target.read_bytes(), ctype)

    def _events(self) -> None:
        state = self.server.state
        self._headers(HTTPStatus.OK, "text/event-stream")
        self.send_header("Connection", "keep-alive")
        self.end_headers()
        seq, sent = -1, 0
        while not self.server.closing.is_set():
            new = state.wait(seq, 1.0)
            if new == seq:
                self.wfile.write(b": keep-alive\n\n")
                self.wfile.flush()
                continue
            seq = new
            snap = state.snapshot()
            ticks = state.ticks()
            snap["structure_len"] = len(state.structure)
            snap["mode"] = state.mode
            snap["first"] = min(sent, len(ticks))
            snap["records"] = ticks[snap["first"] :]
            sent = len(ticks)
            self.wfile.write(b"data: " + json_bytes(snap) + b"\n\n")
            self.wfile.flush()


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, addr: tuple[str, int], state: ViewerState) -> None:
        super().__init__(addr, _Handler)
        self.state = state
        self.closing = threading.Event()
        self.hosts = allowed_hosts(addr[0], int(self.server_address[1]))


def allowed_hosts(bound: str, port: int) -> frozenset[str]:
    """The ``Host`` headers the viewer answers (lower case): its loopback names with its port
    — ``127.0.0.1:PORT``, ``localhost:PORT``, ``[::1]:PORT`` — and the address it is bound
    to, when that is a single address rather than a wildcard."""
    hosts = {f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"}
    if bound not in ("", "0.0.0.0", "::"):
        hosts.add(f"[{bound}]:{port}" if ":" in bound else f"{bound}:{port}")
    return frozenset(h.lower() for h in hosts)


class ViewerServer:
    """Serves a :class:`ViewerState` on ``127.0.0.1:port`` in a background thread.

    Requests whose ``Host`` header is not one of :func:`allowed_hosts` get 403.

    Args:
        state: what to show.
        port: TCP port (0: any free one; see :attr:`url`).
        host: the address to bind (loopback by default).
    """

    def __init__(self, state: ViewerState, port: int = 0, host: str = "127.0.0.1") -> None:
        self.state = state
        self._server = _Server((host, port), state)
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="viewer", daemon=True
        )

    @property
    def url(self) -> str:
        """The page's address."""
        host, port = self._server.server_address[:2]
        host_s = host.decode() if isinstance(host, bytes) else str(host)
        return f"http://{host_s}:{port}/"

    def start(self) -> ViewerServer:
        """Start serving."""
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving."""
        self._server.closing.set()
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=3.0)

    def __enter__(self) -> ViewerServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
