"""The viewer in headless Chromium: a recorded run's timeline, and live updates."""

from __future__ import annotations

import json
import shutil
import tempfile
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import py_trees
import pytest
from bh_fakes import FakeWorld, serve_world

from behaviours.config import AppConfig, BudgetConfig
from behaviours.recorder import load_run, tree_structure
from behaviours.trees import create_root
from behaviours.viewer import ViewerServer, ViewerState
from behaviours.wiring import run_tree

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


@pytest.fixture
def browser() -> Iterator[Any]:
    """Headless Chromium through selenium; skips when either is missing."""
    if CHROMIUM is None or DRIVER is None:
        pytest.skip("chromium and chromium-driver are not installed")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed")
    profile = tempfile.mkdtemp(prefix="interseg-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-dev-shm-usage",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(a)
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _wait(driver: Any, js_condition: str, timeout_s: float = 10.0) -> Any:
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout_s, poll_frequency=0.02).until(
        lambda d: d.execute_script(f"return {js_condition};")
    )


_SEEN = (
    "({tick: Number(document.body.dataset.tick || -1), trees: document.querySelectorAll('#tree li')"
    ".length, events: document.querySelectorAll('#events tr[data-index]').length,"
    " image: document.getElementById('image').getAttribute('src') || '',"
    " wrench: Number(document.getElementById('wrench').dataset.points || 0),"
    " uncertainty: Number(document.getElementById('uncertainty').dataset.points || 0)})"
)


@pytest.fixture
def recorded_run(sessions, tmp_path) -> Path:  # type: ignore[no-untyped-def]
    py_trees.blackboard.Blackboard.clear()
    a, b = sessions
    cfg = AppConfig(budget=BudgetConfig(max_seconds=30.0, max_pushes=2), tick_period_s=0.005)
    with serve_world(a, FakeWorld(p_wrong=[[0.9, 0.2], [0.9, 0.2]])):
        run_tree(b, cfg, tmp_path)
    py_trees.blackboard.Blackboard.clear()
    return tmp_path / "run.jsonl"


@pytest.mark.slow
def test_recorded_run_loads_and_the_timeline_steps(browser, recorded_run) -> None:  # type: ignore[no-untyped-def]
    state = ViewerState.from_run(recorded_run)
    ticks = [r for r in load_run(recorded_run) if r["kind"] == "tick"]
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        assert browser.find_element("id", "mode").text == "recorded run"
        n_nodes = browser.execute_script("return document.querySelectorAll('#tree li').length")
        assert n_nodes == len(state.structure)
        assert browser.find_element("id", "tick").text == str(ticks[0]["tick"])
        first = browser.execute_script(f"return {_SEEN}")
        # the tree as a tree: each node's kind, subtrees fold and unfold
        kinds = browser.execute_script(
            "return [...document.querySelectorAll('#tree li .kind')].map((k) => k.textContent)"
        )
        assert kinds[0] == "→ᵐ" and "◆" in kinds and "◇" in kinds and "?ᵐ" in kinds
        hidden = "document.querySelectorAll('#tree li[hidden]').length"
        browser.execute_script("document.querySelector('#tree li[data-id=\"1\"] .toggle').click()")
        assert browser.execute_script(f"return {hidden}") == len(state.structure) - 3
        browser.execute_script("document.querySelector('#tree li[data-id=\"1\"] .toggle').click()")
        assert browser.execute_script(f"return {hidden}") == 0
        browser.find_element("id", "next").click()
        _wait(browser, f"document.getElementById('tick').textContent === '{ticks[1]['tick']}'")
        browser.find_element("id", "prev").click()
        _wait(browser, f"document.getElementById('tick').textContent === '{ticks[0]['tick']}'")
        # scrub to the end: the final verdict, the pushes and an image are shown
        browser.execute_script(
            "const t = document.getElementById('timeline'); t.value = t.max;"
            "t.dispatchEvent(new Event('input'));"
        )
        _wait(browser, f"document.getElementById('tick').textContent === '{ticks[-1]['tick']}'")
        assert "every segment is confident" in browser.find_element("id", "verdict").text
        assert "pushed" in browser.find_element("id", "pushes").text
        src = browser.find_element("id", "image").get_attribute("src")
        assert src and "/files/images/" in src
        with urllib.request.urlopen(src) as resp:  # the image link works
            assert resp.read(8) == b"\x89PNG\r\n\x1a\n"
        # the event log and each segment's uncertainty grew along the timeline
        last = browser.execute_script(f"return {_SEEN}")
        assert last["events"] > first["events"] and last["uncertainty"] > first["uncertainty"]
        # the timeline's axis: seconds, and a marker for every event of the run
        marks = browser.execute_script(
            "return Number(document.getElementById('axis').dataset.marks)"
        )
        assert marks == last["events"] > 0
        assert browser.find_element("id", "axis").text.endswith(" s")
        # the blackboard shows no raw numbers: arrays by their shape, long lists folded
        board = browser.find_element("id", "blackboard").text
        assert "array " in board or "list of" in board
        assert not any(len(line) > 400 for line in board.splitlines())
        # the root's status colour is the last record's
        root_class = browser.execute_script(
            "return document.querySelector('#tree li[data-id=\"0\"]').className"
        )
        assert root_class.startswith(ticks[-1]["status"]["0"][0])
        # the plots' axes at round steps, each label once (a short run: tenths of a second)
        xticks = browser.execute_script(
            "return [...document.querySelectorAll('#wrench .xtick')].map((t) => t.textContent)"
        )
        assert len(xticks) == len(set(xticks)) >= 2 and xticks[0] in ("0", "0.0", "0.00"), xticks
        labels = browser.execute_script(
            "return [...document.querySelectorAll('#axis .sec')].map((t) => t.textContent)"
        )
        assert len(labels) == len(set(labels)), labels
        # scrubbed back before the first picture: no picture, said so (not the later one)
        browser.execute_script(
            "const t = document.getElementById('timeline'); t.value = 0;"
            "t.dispatchEvent(new Event('input'));"
        )
        _wait(browser, f"document.getElementById('tick').textContent === '{ticks[0]['tick']}'")
        first_image = ticks[0].get("links", {}).get("image")
        src = browser.find_element("id", "image").get_attribute("src")
        if first_image:  # a slow first tick already holds the first capture: that one is shown
            assert src and src.endswith(first_image)
        else:
            assert src in (None, "")
            assert browser.find_element("id", "noimage").is_displayed()
        assert not ticks[0].get("bb", {}).get("/loop/verdict")
        assert browser.find_element("id", "verdict").text == ""  # not yet set at tick 0


@pytest.mark.slow
def test_live_updates_arrive(browser) -> None:  # type: ignore[no-untyped-def]
    state = ViewerState()
    root = create_root()
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(root))
        status = {str(i): ["R", f"working {i}"] for i in range(len(state.structure))}
        state.feed({"tick": 5, "status": status, "bb": {"/budget/pushes": 1}})
        _wait(browser, "document.body.dataset.tick === '5'")
        assert browser.find_element("id", "mode").text == "live"
        rows = browser.execute_script("return document.querySelectorAll('#tree li.R').length")
        assert rows == len(state.structure)
        state.feed(
            {
                "tick": 6,
                "status": {"0": ["S", "done"]},
                "bb": {"/loop/verdict": "every segment is confident"},
            }
        )
        _wait(browser, "document.body.dataset.tick === '6'")
        assert "every segment is confident" in browser.find_element("id", "verdict").text
        bb_text = browser.find_element("id", "blackboard").text
        assert "/budget/pushes" in bb_text  # earlier keys stay on the board


def test_state_api_serves_json_without_a_browser() -> None:
    state = ViewerState(tree_structure(create_root()))
    state.feed({"tick": 3, "status": {"0": ["R", ""]}, "bb": {"/run/round": 1}})
    with ViewerServer(state) as server, urllib.request.urlopen(server.url + "api/state") as r:
        data = json.loads(r.read())
    assert data["mode"] == "live" and data["state"]["tick"] == 3
    assert data["structure"][0]["name"] == "interseg"


# ------------------------------------------------------------------------------ hostile input

# Each payload sets window.__pwned if the page ever runs it: markup in text, a quote that
# leaves an attribute (and focuses itself to fire its handler), a string that closes a JS
# literal.
PAYLOADS = (
    '"><img src=x onerror="window.__pwned=1">',
    "'');window.__pwned=2;//",
    "<script>window.__pwned=3</script>",
    'x" tabindex="1" autofocus onfocus="window.__pwned=4" y="',
)


def _hostile_records() -> list[dict[str, Any]]:
    nodes = [
        {"id": i, "name": p, "type": "Sequence", "parent": None if i == 0 else 0, "depth": 1}
        for i, p in enumerate(PAYLOADS)
    ]
    status = {str(i): ["R", p] for i, p in enumerate(PAYLOADS)}
    bb = {
        PAYLOADS[0]: PAYLOADS[1],
        "/ask/transcript": [{"speaker": p, "text": p, "act": p} for p in PAYLOADS],
        "/push/events": [{"target_name": p, "status": p, "reason": p} for p in PAYLOADS],
        "/loop/verdict": PAYLOADS[0],
    }
    return [
        {"kind": "tree", "nodes": nodes, "keys": []},
        {"kind": "tick", "tick": 1, "status": status, "tip": 0, "bb": bb, "links": {}},
        {"kind": "end", "verdict": PAYLOADS[1], "metrics": {}},
    ]


def _assert_shown_as_text(browser: Any) -> None:
    _wait(browser, "document.body.dataset.tick === '1'")
    assert browser.execute_script("return window.__pwned") is None
    assert browser.execute_script("return document.querySelectorAll('img').length") == 1
    assert browser.execute_script("return document.querySelectorAll('script').length") == 1
    assert not browser.execute_script("return document.querySelector('[onfocus]')")
    names = browser.execute_script(
        "return [...document.querySelectorAll('#tree .name')].map((e) => e.textContent)"
    )
    assert names == list(PAYLOADS)
    for box in ("tree", "blackboard", "transcript", "pushes"):
        shown = browser.execute_script(f"return document.getElementById('{box}').textContent")
        assert all(p in shown for p in PAYLOADS[:2]), (box, shown)


@pytest.mark.slow
def test_a_hostile_run_file_is_shown_as_text_and_runs_no_script(browser, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "run.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in _hostile_records()), encoding="utf-8")
    with ViewerServer(ViewerState.from_run(path)) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        _assert_shown_as_text(browser)
        assert PAYLOADS[1] in browser.find_element("id", "verdict").text


@pytest.mark.slow
def test_a_hostile_live_snapshot_is_shown_as_text_and_runs_no_script(browser) -> None:  # type: ignore[no-untyped-def]
    tree, tick, _ = _hostile_records()
    state = ViewerState()
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        # as a peer publishes it on tree/snapshot: the tick as JSON text, an image that is
        # not an image
        data = {**tick, "nodes": tree["nodes"], "image_data": "javascript:window.__pwned=5"}
        state.feed({"json": json.dumps(data)})
        _assert_shown_as_text(browser)
        assert not browser.find_element("id", "image").get_attribute("src")


def _raw_get(url: str, host: str | None, path: str = "/") -> tuple[int, dict[str, str]]:
    """A GET with exactly this Host header (``None``: none), as a rebinding page would send."""
    import socket

    port = int(url.rstrip("/").rsplit(":", 1)[1])
    lines = [f"GET {path} HTTP/1.1", *([f"Host: {host}"] if host is not None else [])]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(("\r\n".join([*lines, "Connection: close", "", ""])).encode())
        raw = b""
        while chunk := s.recv(65536):
            raw += chunk
    head = raw.split(b"\r\n\r\n", 1)[0].decode("latin-1").split("\r\n")
    headers = dict(h.split(": ", 1) for h in head[1:])
    return int(head[0].split()[1]), {k.lower(): v for k, v in headers.items()}


def test_requests_for_another_host_are_refused() -> None:
    state = ViewerState(tree_structure(create_root()))
    with ViewerServer(state) as server:
        port = server.url.rstrip("/").rsplit(":", 1)[1]
        for path in ("/", "/api/state", "/api/run", "/app.js"):
            assert _raw_get(server.url, "evil.example", path)[0] == 403, path
            assert _raw_get(server.url, f"evil.example:{port}", path)[0] == 403, path
        assert _raw_get(server.url, None)[0] == 403
        assert _raw_get(server.url, "127.0.0.1:1")[0] == 403  # another port
        for name in ("127.0.0.1", "localhost", "[::1]", "LOCALHOST"):
            host = f"{name}:{port}"
            assert _raw_get(server.url, host)[0] == 200, host


def test_every_response_forbids_inline_script_and_other_origins(tmp_path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "images").mkdir()
    (tmp_path / "images" / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (tmp_path / "evil.html").write_text("<script>alert(1)</script>")
    state = ViewerState(tree_structure(create_root()), run_dir=tmp_path)
    with ViewerServer(state) as server:
        host = server.url.split("//")[1].rstrip("/")
        for path in ("/", "/app.js", "/api/state", "/files/images/a.png", "/nothing"):
            _, headers = _raw_get(server.url, host, path)
            csp = headers["content-security-policy"]
            assert "default-src 'none'" in csp and "script-src 'self';" in csp, path
            assert "unsafe-inline" not in csp and "unsafe-eval" not in csp
            assert headers["x-content-type-options"] == "nosniff"
        assert _raw_get(server.url, host, "/app.js")[1]["content-type"].startswith(
            "text/javascript"
        )
        # a run folder's files: its images only, nothing a browser would run
        assert _raw_get(server.url, host, "/files/images/a.png")[0] == 200
        assert _raw_get(server.url, host, "/files/evil.html")[0] == 404


def test_a_snapshot_as_published_on_the_bus_is_shown() -> None:
    """``interseg viewer --connect`` feeds each ``tree/snapshot``'s data as published: the tick
    as JSON text; non-finite numbers still reach the page as JSON it can parse."""
    state = ViewerState()
    tick = {"tick": 7, "status": {"0": ["R", "x"]}, "bb": {"/run/round": float("nan")}}
    state.feed({"json": json.dumps(tick)})
    with ViewerServer(state) as server, urllib.request.urlopen(server.url + "api/state") as r:
        data = json.loads(r.read(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert data["state"]["tick"] == 7 and data["state"]["bb"] == {"/run/round": None}


# ------------------------------------------------------------------ the live viewer of a run


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Lines:
    """A process's stderr lines, read as they come."""

    def __init__(self, proc: Any) -> None:
        import threading

        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream: Any) -> None:
        for line in stream:
            with self._cond:
                self.lines.append(line)
                self._cond.notify_all()

    def wait_for(self, text: str, timeout_s: float) -> str:
        with self._cond:
            ok = self._cond.wait_for(lambda: any(text in x for x in self.lines), timeout=timeout_s)
            assert ok, f"no line with {text!r} in {timeout_s} s:\n{''.join(self.lines)}"
            return next(x for x in self.lines if text in x)


@pytest.mark.slow
@pytest.mark.timeout(600)  # a twin run watched from two pages: minutes on a loaded machine
def test_explore_viewer_steps_back_live_and_stays_as_a_recorded_run(browser, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """`interseg explore --viewer PORT --listen EP` and `interseg viewer --connect EP`, one
    run watched in both modes: while the run goes the timeline grows and can be stepped back;
    the tree, the event log, the picture, the wrench and uncertainty plots and each push's
    before/after pictures follow the run; when it ends the embedded page stays, as the
    recorded run, until Ctrl-C; the connected page shows the same run from its snapshots and,
    when the run's end record arrives on the bus, its verdict, as a recorded run to scrub."""
    import signal
    import subprocess
    import sys

    here = Path(__file__).resolve().parent
    port, vport = _free_port(), _free_port()
    listen = f"tcp/127.0.0.1:{_free_port()}"
    cmd = [sys.executable, "-m", "behaviours.cli", "explore", "--scene"]
    cmd += [str(here / "tiny_scene.yaml"), "--report", str(tmp_path), "--viewer", str(port), "-q"]
    cmd += ["--listen", listen]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    viewer = None
    try:
        err = _Lines(proc)
        err.wait_for("live viewer at", 60)
        vcmd = [sys.executable, "-m", "behaviours.cli", "viewer", "--connect", listen]
        vcmd += ["--port", str(vport)]
        viewer = subprocess.Popen(vcmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        verr = _Lines(viewer)
        verr.wait_for("interseg viewer: live at", 60)
        browser.get(f"http://127.0.0.1:{port}/")
        _wait(browser, "document.body.dataset.ready === '1'", 30)
        assert browser.find_element("id", "mode").text.startswith("live")
        embedded_tab = browser.current_window_handle
        browser.switch_to.new_window("tab")
        browser.get(f"http://127.0.0.1:{vport}/")
        _wait(browser, "document.body.dataset.ready === '1'", 30)
        connected_first = browser.execute_script(f"return {_SEEN}")
        browser.switch_to.window(embedded_tab)
        # the run goes on: ticks arrive, the world's picture and the event log follow it
        _wait(browser, "document.querySelector('#events tr.push') !== null", 240)
        first_src = browser.find_element("id", "image").get_attribute("src")
        assert first_src and "/files/images/" in first_src
        assert browser.execute_script("return Number(document.getElementById('timeline').max)") > 5
        # step back while live: an earlier tick is shown and stays while newer ones arrive
        browser.find_element("id", "prev").click()
        browser.find_element("id", "prev").click()
        held = browser.execute_script("return Number(document.body.dataset.index)")
        _wait(
            browser,
            f"Number(document.getElementById('timeline').max) > {held + 3} && "
            f"Number(document.body.dataset.index) === {held}",
            120,
        )
        assert browser.find_element("id", "follow").is_displayed()
        browser.find_element("id", "follow").click()
        _wait(browser, "document.getElementById('follow').hidden")
        # each push: a before and an after picture, both served
        _wait(browser, "document.querySelectorAll('#pairs img').length >= 2", 240)
        _wait(
            browser,
            "[...document.querySelectorAll('#pairs img')].every((i) => i.naturalWidth > 0)",
        )
        # the plots: the wrench measured during the push, each segment's p(wrong)
        _wait(browser, "Number(document.getElementById('wrench').dataset.points) > 0", 60)
        assert browser.execute_script(f"return {_SEEN}")["uncertainty"] > 0
        # the connected viewer (its own process, fed by tree/snapshot) follows the same run
        browser.switch_to.window(next(h for h in browser.window_handles if h != embedded_tab))
        _wait(browser, "document.querySelectorAll('#events tr.push').length > 0", 120)
        _wait(browser, "Number(document.getElementById('wrench').dataset.points) > 0", 60)
        later = browser.execute_script(f"return {_SEEN}")
        assert later["tick"] > connected_first["tick"], (connected_first, later)
        assert later["trees"] > 0 and later["events"] > connected_first["events"]
        assert later["image"] and later["image"] != connected_first["image"]
        assert later["uncertainty"] > 0
        assert browser.find_element("id", "mode").text.startswith("live")
        connected_tab = browser.current_window_handle
        browser.switch_to.window(embedded_tab)
        # the run ends: the page stays, now the recorded run, and still steps
        err.wait_for("the viewer stays at", 300)
        _wait(browser, "document.body.dataset.mode === 'run'", 30)
        assert "recorded run" in browser.find_element("id", "mode").text
        verdict = browser.find_element("id", "verdict").text
        assert verdict.startswith("verdict:")
        last_src = browser.find_element("id", "image").get_attribute("src")
        assert last_src != first_src  # the picture changed as the run went
        browser.execute_script(
            "const t = document.getElementById('timeline'); t.value = 0;"
            "t.dispatchEvent(new Event('input'));"
        )
        _wait(browser, "document.body.dataset.index === '0'")
        browser.find_element("id", "next").click()
        _wait(browser, "document.body.dataset.index === '1'")
        # the connected page: the run's end arrived on the bus; it shows the verdict and is
        # now a recorded run of the snapshots it received, scrubbable
        verr.wait_for("the run is over", 60)
        browser.switch_to.window(connected_tab)
        _wait(browser, "document.body.dataset.mode === 'run'", 30)
        assert "recorded run" in browser.find_element("id", "mode").text
        _wait(browser, "document.getElementById('verdict').textContent.startsWith('verdict:')")
        ended = browser.execute_script(f"return {_SEEN}")
        assert ended["tick"] >= later["tick"] and ended["events"] >= later["events"]
        n = browser.execute_script("return Number(document.getElementById('timeline').max)")
        assert n > 5
        browser.execute_script(
            "const t = document.getElementById('timeline'); t.value = 0;"
            "t.dispatchEvent(new Event('input'));"
        )
        _wait(browser, "document.body.dataset.index === '0'")
        assert browser.execute_script(f"return {_SEEN}")["image"] != ended["image"]
        browser.execute_script(
            f"const t = document.getElementById('timeline'); t.value = {n};"
            "t.dispatchEvent(new Event('input'));"
        )
        _wait(browser, f"document.body.dataset.index === '{n}'")
        assert browser.find_element("id", "verdict").text == verdict
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        for p in (proc, viewer):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()


def test_the_viewer_palette_is_the_pictures_palette() -> None:
    """app.js draws a segment in the tint its pictures give its colour name."""
    import re

    from behaviours.images import NAME_RGB, NEUTRAL_RGB

    js = (Path(__file__).parents[2] / "behaviours/viewer/static/app.js").read_text()
    block = re.search(r"const NAME_RGB = \{(.*?)\};", js, re.S)
    assert block is not None
    got = {
        k: tuple(int(x) for x in v.split(","))
        for k, v in re.findall(r"(\w+): \[([\d, ]+)\]", block.group(1))
    }
    assert got == NAME_RGB
    neutral = re.search(r"const NEUTRAL_RGB = \[([\d, ]+)\];", js)
    assert neutral is not None
    assert tuple(int(x) for x in neutral.group(1).split(",")) == NEUTRAL_RGB


@pytest.mark.slow
def test_each_segment_is_drawn_in_its_colour_and_a_single_ranking_shows(browser) -> None:  # type: ignore[no-untyped-def]
    state = ViewerState()
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(create_root()))
        links = {"tracks": {"1": [1, "new"], "2": [2, "new"]}, "names": {"1": "red", "2": "green"}}
        state.feed({"tick": 1, "elapsed_s": 1.0, "status": {}, "bb": {}, "links": links})
        state.feed({"tick": 2, "elapsed_s": 2.0, "bb": {"/rank/ranking": [[2, 0.6], [1, 0.1]]}})
        state.feed({"tick": 3, "elapsed_s": 4.0, "bb": {"/budget/pushes": 0}})
        _wait(browser, "document.body.dataset.tick === '3'")
        lines = browser.execute_script(
            "return [...document.querySelectorAll('#uncertainty polyline.series')].map("
            "(p) => [p.getAttribute('stroke'), p.getAttribute('points').split(' ').length])"
        )
        legend = browser.find_element("css selector", "#uncertainty .legend").text
    # ranked once, each segment still shows: a line from its ranking to the tick shown
    assert sorted(c for c, _ in lines) == ["rgb(220,30,40)", "rgb(40,170,60)"]
    assert all(n >= 2 for _, n in lines), lines
    assert "#1 red (1)" in legend and "#2 green (1)" in legend


@pytest.mark.slow
def test_a_question_shows_when_asked_and_turns_when_said(browser) -> None:  # type: ignore[no-untyped-def]
    state = ViewerState()
    q = {"act": "CheckScene", "speaker": "robot", "text": "I think there are three objects."}
    t0 = 1.8e9
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(create_root()))
        state.feed(
            {
                "tick": 1,
                "t": t0 + 4.0,
                "elapsed_s": 4.0,
                "status": {},
                "bb": {},
                "links": {"question": q},
            }
        )
        _wait(browser, "document.body.dataset.tick === '1'")
        asking = browser.find_element("id", "transcript").text
        turns = [
            {"t": t0 + 4.1, "speaker": "robot", "text": q["text"], "act": "CheckScene"},
            {"t": t0 + 25.0, "speaker": "user", "text": "yes", "act": "PosFeedback"},
        ]
        bb = {"/ask/transcript": turns}
        state.feed(
            {"tick": 2, "t": t0 + 25.5, "elapsed_s": 25.5, "bb": bb, "links": {"turns": turns}}
        )
        _wait(browser, "document.body.dataset.tick === '2'")
        rows = browser.execute_script(
            "return [...document.querySelectorAll('#events tr[data-index]')].map("
            "(r) => [...r.cells].map((c) => c.textContent))"
        )
        after = browser.find_element("id", "transcript").text
    assert "robot: I think there are three objects." in asking and "asking now" in asking
    assert rows == [
        ["4.0 s", "question", "robot asks: I think there are three objects."],
        ["25.0 s", "answer", "user: yes"],
    ]
    assert "asking now" not in after and "user: yes" in after


@pytest.mark.slow
def test_each_push_and_question_is_one_event_worded_once(browser) -> None:  # type: ignore[no-untyped-def]
    """A push updated by its analysis, and a question the dialog words differently from the
    recorder, each give one event (the analysis its own "analysed" one), on the log and the
    timeline alike."""
    state = ViewerState()
    t0 = 1.8e9
    push = {"t": t0 + 2.0, "target": 5, "target_name": "segment 5 (red)", "step": 1}
    push |= {"round": 0, "status": "pushed", "reason": "pushed"}
    analysed = {**push, "moved": True, "verified": True, "motion_m": 0.135}
    pair = {"push": 1, "before": "", "after": "", "target": "segment 5 (red)", "moved": True}
    pair |= {"motion_m": 0.135}
    args = {"object": {"id": 10}, "nobjects": 2, "relation": "InFrontOf"}
    q = {"act": "RequestResegment", "speaker": "robot", "args": args}
    q |= {"text": "Are the objects in it in front of each other?"}
    said = {"t": t0 + 6.1, "speaker": "robot", "act": "RequestResegment"}
    said |= {"args": {**args, "object": {"id": 10, "color": "yellow"}}}
    said |= {"text": "Are the objects in the yellow segment in front of each other?"}
    answer = {"t": t0 + 9.0, "speaker": "user", "act": "AssertResegment"}
    answer |= {"text": "they are next to each other"}
    records: list[dict[str, Any]] = [
        {"tick": 1, "t": t0 + 2.0, "elapsed_s": 2.0, "status": {}, "bb": {}},
        {"tick": 2, "t": t0 + 2.5, "elapsed_s": 2.5, "links": {"push": push}},
        {"tick": 3, "t": t0 + 4.0, "elapsed_s": 4.0, "links": {"push": analysed}},
        {"tick": 4, "t": t0 + 4.0, "elapsed_s": 4.0, "links": {"push_images": pair}},
        {"tick": 5, "t": t0 + 6.0, "elapsed_s": 6.0, "links": {"question": q}},
        {"tick": 6, "t": t0 + 9.1, "elapsed_s": 9.1, "links": {"turns": [said, answer]}},
    ]
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(create_root()))
        for r in records:
            state.feed(r)
        _wait(browser, "document.body.dataset.tick === '6'")
        rows = browser.execute_script(
            "return [...document.querySelectorAll('#events tr[data-index]')].map("
            "(r) => [...r.cells].map((c) => c.textContent))"
        )
        marks = browser.execute_script("return document.getElementById('axis').dataset.marks")
        # the axis and its markers by time (0 to the last tick's 9.1 s, as the plots are),
        # not by tick number; every marker's kind is in the legend
        placed = browser.execute_script(
            "return [...document.querySelectorAll('#axis > span')].map("
            "(m) => [m.className, Number(m.dataset.s), m.offsetLeft / m.parentNode.clientWidth])"
        )
        legend = browser.execute_script(
            "return [...document.querySelectorAll('#axis-bar .legend .mark')].map("
            "(m) => m.className.replace('mark ', ''))"
        )
        header = browser.find_element("id", "verdict").text
    assert header == ""  # no verdict set in these ticks: none shown
    kinds = [c.split()[1] for c, _, _ in placed if c.startswith("mark")]
    assert kinds == ["push", "analysis", "question", "answer"] and set(kinds) <= set(legend)
    assert [s for c, s, _ in placed if c.startswith("mark")] == [2.5, 4.0, 6.0, 9.0]
    secs = [s for c, s, _ in placed if c == "sec"]
    assert secs == [0, 2, 4, 6, 8], secs  # round steps of seconds
    for c, s, x in placed:  # each at its seconds' share of the axis
        assert x == pytest.approx(s / 9.1, abs=0.01), (c, s, x)
    assert rows == [
        ["2.5 s", "push", "push segment 5 (red): pushed"],
        ["4.0 s", "analysis", "push 1 (segment 5 (red)) analysed: moved 0.135 m"],
        ["6.0 s", "question", "robot asks: " + said["text"]],
        ["9.0 s", "answer", "user: they are next to each other"],
    ]
    assert marks == "4"


@pytest.mark.slow
def test_segments_of_one_colour_are_told_apart_in_the_uncertainty_plot(browser) -> None:  # type: ignore[no-untyped-def]
    """Six red segments: six red lines, each in its own line style with its number at its end,
    and a legend that names each (its number and its colour name) with that style."""
    state = ViewerState()
    ids = [str(i) for i in range(1, 7)]
    links = {"tracks": {i: [int(i), "new"] for i in ids}, "names": dict.fromkeys(ids, "red")}
    ranking = [[int(i), 0.1 * int(i)] for i in ids]
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(create_root()))
        state.feed({"tick": 1, "elapsed_s": 1.0, "status": {}, "bb": {}, "links": links})
        state.feed({"tick": 2, "elapsed_s": 2.0, "bb": {"/rank/ranking": ranking}})
        state.feed({"tick": 3, "elapsed_s": 4.0, "bb": {"/budget/pushes": 0}})
        _wait(browser, "document.body.dataset.tick === '3'")
        lines = browser.execute_script(
            "return [...document.querySelectorAll('#uncertainty polyline.series')].map("
            "(p) => [p.getAttribute('stroke'), p.getAttribute('stroke-dasharray') || ''])"
        )
        tags = browser.execute_script(
            "return [...document.querySelectorAll('#uncertainty text.endtag')]"
            ".map((t) => t.textContent)"
        )
        keys = browser.execute_script(
            "return [...document.querySelectorAll('#uncertainty .legend svg.key line')]"
            ".map((l) => l.getAttribute('stroke-dasharray') || '')"
        )
        legend = browser.find_element("css selector", "#uncertainty .legend").text
    assert len(lines) == 6 and {c for c, _ in lines} == {"rgb(220,30,40)"}
    assert len({d for _, d in lines}) == 6, lines  # six line styles
    assert sorted(tags) == [f"#{i}" for i in ids]
    assert keys == [d for _, d in lines]  # the legend shows each line's style
    assert all(f"#{i} red" in legend for i in ids), legend


@pytest.mark.slow
def test_a_confirmed_scene_is_said_so_and_a_scrubbed_live_position_has_seconds(browser) -> None:  # type: ignore[no-untyped-def]
    state = ViewerState()
    t0 = 1.8e9
    yes = {"t": t0 + 3.0, "speaker": "user", "text": "yes", "act": "ConfirmScene"}
    with ViewerServer(state) as server:
        browser.get(server.url)
        _wait(browser, "document.body.dataset.ready === '1'")
        state.feed_tree(tree_structure(create_root()))
        state.feed({"tick": 1, "t": t0 + 1.0, "elapsed_s": 1.0, "status": {}, "bb": {}})
        state.feed({"tick": 2, "t": t0 + 3.1, "elapsed_s": 3.1, "links": {"turns": [yes]}})
        bb = {"/loop/verdict": "every segment is confident"}
        state.feed({"tick": 3, "t": t0 + 3.2, "elapsed_s": 3.2, "bb": bb})
        _wait(browser, "document.body.dataset.tick === '3'")
        rows = browser.execute_script(
            "return [...document.querySelectorAll('#events tr[data-index]')].map("
            "(r) => r.cells[2].textContent)"
        )
        header = browser.find_element("id", "verdict").text  # the header: the log's words
        browser.find_element("id", "prev").click()  # scrubbed back while the run goes on
        _wait(browser, "document.body.dataset.index === '1'")
        before = browser.find_element("id", "verdict").text  # before the verdict was set
        state.feed({"tick": 4, "t": t0 + 5.0, "elapsed_s": 5.0, "bb": {"/budget/pushes": 0}})
        _wait(browser, "document.getElementById('position').textContent.startsWith('2 / 4')")
        position = browser.find_element("id", "position").text
    assert rows[-1] == "verdict: the person confirmed the scene (every segment is confident)"
    assert header == rows[-1] and before == ""
    assert position == "2 / 4 · 3.1 s (latest 5.0 s)"
