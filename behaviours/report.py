"""The report of a run: ``report.html`` (what the run was, how it ended, the metrics, the
result beside the frame and the ground truth, plots, the segmentation after each step, the
pushes, the dialog, the tree) and ``metrics.json`` (:mod:`behaviours.run_metrics` computes it).

One HTML page: one function per section (``_…_section``, ``_plots``, ``_final_pictures``),
which :func:`write_report` puts in order.

Over 500 lines because the page is written here section by section, one small function each,
in the order a reader meets them; the metrics are computed in :mod:`behaviours.run_metrics`.
"""

from __future__ import annotations

import datetime
import html
import importlib.metadata
import json
import logging
import shlex
import shutil
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from behaviours.steps.finish import worded_verdict
from bus.wording import counted

log = logging.getLogger(__name__)


def version() -> str:
    """interseg's version, and the commit of a git checkout (``+changes`` when it has
    uncommitted changes)."""
    try:
        v = importlib.metadata.version("interseg")
    except importlib.metadata.PackageNotFoundError:
        v = "unknown"
    repo = Path(__file__).resolve().parents[1]
    if not (repo / ".git").exists():
        return v
    try:
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return v
    return f"{v} (commit {head}{' +changes' if dirty else ''})"


def describe_run(
    cfg: Any,
    scene: str | None = None,
    seed: int | None = None,
    argv: list[str] | None = None,
    replay: str | None = None,
) -> dict[str, Any]:
    """What the report says the run was: the command, scene, seed, version, date (UTC) and
    the whole configuration (``cfg``, a dataclass; push defaults not yet built are shown as
    ``"defaults"``); a ``replay`` (its file) has no scene seed and says so."""
    from behaviours.recorder import summarise

    if replay is not None:
        scene = scene if scene is not None else f"replay of {replay}"

    args = sys.argv[1:] if argv is None else argv
    return {
        "command": "interseg " + " ".join(shlex.quote(a) for a in args),
        "scene": scene if scene is not None else "not known to this process (--no-embedded)",
        "seed": seed
        if seed is not None
        else (f"none (replay of {replay})" if replay is not None else "none"),
        "version": version(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "config": summarise(cfg),
    }


#: How a verdict begins when the run ended before its tree had done its work (stopped by the
#: guard, a node lost, Ctrl-C, the time budget spent).
EARLY_ENDINGS = ("stopped", "failed", "interrupted", "out of time")


def ended_early(verdict: str) -> bool:
    """Whether ``verdict`` says the run ended early (:data:`EARLY_ENDINGS`; no verdict: the
    tree never finished)."""
    return not verdict or verdict.startswith(EARLY_ENDINGS)


def how_it_ended(verdict: str) -> str:
    """How the run ended, in words for a heading: ``ended early: …`` or ``finished: …``."""
    if not verdict:
        return "ended early: the tree did not finish"
    return f"{'ended early' if ended_early(verdict) else 'finished'}: {verdict}"


def tree_title(title: str, when: str) -> str:
    """The tree drawing's title: the run's ``title`` and ``when`` its statuses are from."""
    return f"interseg: the behaviour tree of this run ({title}), {when}"


def redraw_final_tree(root: py_trees.behaviour.Behaviour, out_dir: Path, title: str) -> None:
    """Redraw ``tree.svg`` with each node's status after the run ended (the report drew it
    from inside the run, while its own step ran), titled with how the run ended (the verdict
    the report wrote to ``metrics.json``, in its words)."""
    if not (out_dir / "tree.svg").exists():
        return
    try:
        written = json.loads((out_dir / "metrics.json").read_text("utf-8"))
        verdict = str(written.get("ended") or written.get("verdict") or "")
    except (OSError, ValueError, AttributeError):
        verdict = ""
    tree_image(root, out_dir, tree_title(title, f"status when the run {how_it_ended(verdict)}"))


def tree_image(
    root: py_trees.behaviour.Behaviour,
    out_dir: Path,
    title: str = "interseg: the behaviour tree",
    status: Mapping[int, Status] | None = None,
) -> str:
    """Draw the tree as ``tree.svg`` (graphviz), each node filled by its status (``status``:
    by position in :func:`behaviours.tree_drawing.walk`; default: each node's now); returns
    its name, or "" without graphviz."""
    from behaviours.tree_drawing import dot_tree, walk

    if shutil.which("dot") is None:
        return ""
    if status is None:
        status = {i: d.node.status for i, d in enumerate(walk(root))}
    try:
        svg = subprocess.run(
            ["dot", "-Tsvg"],
            input=dot_tree(root, title, status, left_to_right=True).encode(),
            capture_output=True,
            check=True,
            timeout=30,
        ).stdout
    except Exception:
        log.warning("could not draw the tree with graphviz", exc_info=True)
        return ""
    (out_dir / "tree.svg").write_bytes(svg)
    return "tree.svg"


def _table(rows: list[dict[str, Any]], cols: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(r.get(c, '')))}</td>" for c in cols) + "</tr>"
        for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _metres(value: Any) -> str:
    """`` 0.123 m`` for a number, nothing for ``None``."""
    return "" if value is None else f" {float(value):.3f} m"


def _seconds(value: Any) -> str:
    """``12.3 s`` for a number, nothing otherwise."""
    return f"{float(value):.1f} s" if isinstance(value, (int, float)) else ""


def _run_section(run_info: Mapping[str, Any]) -> str:
    """What the run was: scene, seed, command, version, date…, and its configuration."""
    if not run_info:
        return ""
    config = run_info.get("config")
    rows = [{"": k, "value": v} for k, v in run_info.items() if k != "config"]
    cfg_html = (
        "<details><summary>configuration</summary><pre>"
        f"{html.escape(json.dumps(config, indent=1, default=str))}</pre></details>"
        if config is not None
        else ""
    )
    return f"<h2>The run</h2>{_table(rows, ['', 'value'])}{cfg_html}"


def _tracks_table(images: list[dict[str, Any]]) -> str:
    """One row per segment as it went through the steps (its number and colour name at each
    step), so a segment renumbered by a later step can be followed."""
    rows: dict[int, dict[str, Any]] = {}
    cols = ["segment"]
    for k, im in enumerate(images):
        col = f"step {im['step']}"
        if col in cols:  # a step drawn twice (its segments became confident)
            col = f"{col} ({k + 1})"
        cols.append(col)
        names = im.get("names", {})
        for sid, (track, how) in (im.get("tracks") or {}).items():
            row = rows.setdefault(int(track), {"segment": f"#{track}"})
            star = "*" if int(sid) in im.get("confident", []) else ""
            note = " (by colour)" if how == "colour" else ""
            row[col] = f"{sid}{star} {names.get(str(sid), '')}{note}".strip()
    if not rows:
        return ""
    return (
        "<p>Each row is one segment through the run: its number (and colour name) at each "
        "step; * confident; a segment that moved is followed by its colour.</p>"
        + _table([rows[t] for t in sorted(rows)], cols)
    )


def _plots(
    out_dir: Path,
    images: list[dict[str, Any]],
    push_pictures: list[dict[str, Any]],
    forces: list[tuple[float, float]],
    push_spans: list[tuple[float, float]],
    force_limit_N: float | None,
    metrics_s: float | None = None,
) -> str:
    """The report's plots as files beside it: confident segments and the wrench over time."""
    from behaviours import plotting

    parts = []
    try:
        times = [float(p["at_s"]) for p in push_pictures if "at_s" in p]
        run_s = metrics_s if metrics_s else None
        timed = [im for im in images if "at_s" in im]
        if timed:
            data = plotting.confident_over_time(timed, times, run_s)
            (out_dir / "images" / "confident_over_time.png").write_bytes(data)
            parts.append(
                '<img src="images/confident_over_time.png" alt="segments confident over time">'
            )
        else:
            parts.append("<p>No segmentation in this run: no plot of segments over time.</p>")
        fig6 = [
            SimpleNamespace(
                push=int(im.get("pushes", 0)),
                n=im["fig6"]["n"],
                segmentation_ratio=im["fig6"]["segmentation_ratio"],
                false_positive_rate=im["fig6"]["false_positive_rate"] or 0.0,
            )
            for im in images
            if im.get("fig6") and im["fig6"]["segmentation_ratio"] is not None
        ]
        if fig6:
            plotting.plot_fig6(
                fig6,
                out_dir / "images" / "fig6.png",
                "this run: Fig. 6 measures of each segmentation step against the ground truth",
                x_label="pushes made before the step (count); n: objects seen",
            )
            parts.append('<img src="images/fig6.png" alt="Fig. 6 measures after each push">')
        if forces:
            data = plotting.wrench_over_time(forces, push_spans, force_limit_N or 0.0, run_s)
            (out_dir / "images" / "wrench.png").write_bytes(data)
            parts.append('<img src="images/wrench.png" alt="the wrench during the run">')
        else:
            limit = f" (the guard's limit: {force_limit_N:g} N)" if force_limit_N else ""
            parts.append(f"<p>No wrench reading in this run{limit}: no plot of the force.</p>")
    except Exception:
        log.warning("could not draw the report's plots", exc_info=True)
    return f"<h2>Over the run</h2>{''.join(parts)}" if parts else ""


def _final_pictures(out_dir: Path, final: Mapping[str, Any] | None, result: str) -> str:
    """The last frame as the camera saw it, its ground truth and the result side by side."""
    from behaviours.images import frame_picture, overlay, png_bytes

    if not final or final.get("rgb") is None:
        return ""
    figs = []
    try:
        (out_dir / "images" / "final_raw.png").write_bytes(png_bytes(frame_picture(final["rgb"])))
        figs.append(("images/final_raw.png", "the last frame, as the camera saw it"))
        if final.get("gt") is not None:
            gt = np.asarray(final["gt"])
            (out_dir / "images" / "final_ground_truth.png").write_bytes(
                png_bytes(overlay(final["rgb"], gt, names={}))
            )
            figs.append(("images/final_ground_truth.png", "the twin's ground truth (objects)"))
    except Exception:
        log.warning("could not draw the last frame", exc_info=True)
        return ""
    if result:
        figs.append((result, "the result: the last segmentation"))
    return "<h2>The result beside the frame and the ground truth</h2>" + "".join(
        f'<figure><img src="{html.escape(p)}" width="400"><figcaption>{html.escape(c)}'
        "</figcaption></figure>"
        for p, c in figs
    )


def _steps_section(images: list[dict[str, Any]]) -> str:
    """The segmentation after each step, one figure each, then the table that follows each
    segment through the steps."""
    steps = "".join(
        f'<figure><img src="{html.escape(im["path"])}" width="480">'
        f"<figcaption>step {im['step']} ({html.escape(str(im['source']))})"
        f"{', at ' + _seconds(im.get('at_s')) if 'at_s' in im else ''}: "
        f"{counted(im['segments'], 'segment')}, confident: "
        f"{', '.join(str(c) for c in im['confident']) or 'none'}</figcaption></figure>"
        for im in images
    )
    return (
        "<h2>Segmentation after each step</h2>\n<p>Segments are tinted and numbered; * and a "
        "thick outline mark confident segments, a white outline what moved in the last "
        f"push.</p>{steps or '<p>no segmentation</p>'}\n{_tracks_table(images)}"
    )


def _pushes_section(pushes: list[dict[str, Any]], push_pictures: list[dict[str, Any]]) -> str:
    """The push events as a table, then each push's before/after pair."""
    # the push events' fields, as the table's headings name them
    cols = {
        "target_name": "target",
        "outcome": "outcome",
        "arm": "arm",
        "vector_m": "push vector (m)",
        "moved": "moved",
        "motion_m": "motion (m)",
        "analysis": "analysis",
    }
    rows = [
        {cols[k]: _shown(p.get(k, "")) for k in cols} | {"outcome": _outcome(p)} for p in pushes
    ]
    pairs = "".join(
        f'<div><figure><img src="{html.escape(str(p["before"]))}" width="400">'
        f"<figcaption>push {p['push']} before</figcaption></figure>"
        f'<figure><img src="{html.escape(str(p["after"]))}" width="400">'
        f"<figcaption>after: {html.escape(str(p.get('target', '')))}"
        f"{' moved' if p.get('moved') else ' did not move'}"
        f"{_metres(p.get('motion_m'))}"
        "</figcaption></figure></div>"
        for p in push_pictures
    )
    table = _table(rows, list(cols.values())) if rows else "<p>no push</p>"
    return f"<h2>Pushes</h2>\n{table}\n{pairs}"


def _outcome(push: dict[str, Any]) -> str:
    """A push event's status, with its reason when that says more ("failed — out of reach",
    not "pushed — pushed"; the viewer's words, ``pushWords`` in its app.js)."""
    status = str(push.get("status", "") or "")
    reason = str(push.get("reason", "") or "").strip()
    if not reason or reason.lower() == status.lower():
        return status
    return f"{status} — {reason}" if status else reason


def _frames_section(frames: list[str]) -> str:
    """The camera frames as they came, before they were segmented."""
    looks = "".join(
        f'<figure><img src="{html.escape(f)}" width="320"><figcaption>{html.escape(f)}'
        "</figcaption></figure>"
        for f in frames
    )
    return f"<h2>Camera frames as they came</h2>{looks}" if looks else ""


def _dialog_section(transcript: list[dict[str, Any]]) -> str:
    """The dialog's turns: who said what, and the act it was read as."""
    talk = "".join(
        f"<p><b>{html.escape(str(t.get('speaker')))}:</b> {html.escape(str(t.get('text') or ''))}"
        f" <i>{html.escape(str(t.get('act')))} {html.escape(json.dumps(t.get('args', {})))}</i></p>"
        for t in transcript
    )
    return f"<h2>Dialog</h2>{talk or '<p>no dialog</p>'}"


def _metrics_section(metrics: Mapping[str, Any]) -> str:
    """The metrics against the ground truth, and each object's overlap F."""
    m_rows = [{"metric": k, "value": _shown(v)} for k, v in metrics.items() if k != "per_object_f"]
    per_obj = metrics.get("per_object_f") or {}
    obj_rows = [{"object": k, "F": v, "segmented": _shown(v >= 0.75)} for k, v in per_obj.items()]
    heading = (
        "Metrics against the twin's ground truth"
        if metrics.get("ground_truth")
        else "Metrics (no ground truth for this frame: the segmentation is not scored)"
    )
    return f"<h2>{heading}</h2>{_table(m_rows, ['metric', 'value'])}" + (
        _table(obj_rows, ["object", "F", "segmented"]) if obj_rows else ""
    )


def _shown(value: Any) -> Any:
    """A metric as a reader reads it: yes/no, "not measured" for a missing one."""
    if value is None:
        return "not measured"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return value


def _timing_section(step_timing: list[dict[str, Any]]) -> str:
    """How long each step that ran over ticks took."""
    if not step_timing:
        return ""
    return (
        "<h2>Time per step</h2><p>Each step that ran over ticks: from the tick it started "
        "to the tick it ended; CPU: this process's (every thread) over those runs.</p>"
        + _table(
            [
                {
                    "step": t["step"],
                    "runs": t["runs"],
                    "total (s)": t["total_s"],
                    "mean (s)": t["mean_s"],
                    "longest (s)": t["max_s"],
                    "CPU (s)": t.get("cpu_s", ""),
                }
                for t in step_timing
            ],
            ["step", "runs", "total (s)", "mean (s)", "longest (s)", "CPU (s)"],
        )
    )


def _tree_section(
    out_dir: Path,
    root: py_trees.behaviour.Behaviour,
    title: str,
    verdict: str,
    last_status: Mapping[int, Status] | None,
) -> str:
    """The tree coloured by status, as a drawing (graphviz) and as text, headed by how the run
    ended. A run stopped early has had its tree reset (every node INVALID): it is drawn with
    ``last_status``, each node's status at the last tick before the stop. Otherwise this is
    drawn from inside the run, while the report's step runs; the run redraws the picture when
    it has ended (:func:`redraw_final_tree`)."""
    from behaviours.tree_drawing import status_text, walk

    ending = how_it_ended(verdict)
    if root.status == Status.INVALID and last_status:
        status: Mapping[int, Status] = last_status
        when = f"status at the last tick before the run {ending}"
    else:
        status = {i: d.node.status for i, d in enumerate(walk(root))}
        when = "status while the report was written"
    tree_svg = tree_image(root, out_dir, tree_title(title, when), status)
    picture = (
        f'<div class="tree"><img src="{tree_svg}" alt="the behaviour tree, each node coloured '
        'by its status"></div>'
        if tree_svg
        else ""
    )
    return (
        f"<h2>The tree when the run {html.escape(ending)}</h2>{picture}"
        f"<details><summary>each node's {html.escape(when)}, as text</summary>"
        f"<pre>{html.escape(status_text(root, status))}</pre></details>"
    )


_STYLE = """body{font-family:sans-serif;margin:2em;max-width:1400px}
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px}
figure{display:inline-block;margin:4px}pre{background:#f4f4f4;padding:8px}
.tree{overflow-x:auto;border:1px solid #ccc}.tree img{max-width:none}"""


def write_report(
    out_dir: Path,
    root: py_trees.behaviour.Behaviour,
    metrics: dict[str, Any],
    images: list[dict[str, Any]],
    pushes: list[dict[str, Any]],
    transcript: list[dict[str, Any]],
    verdict: str,
    title: str = "interseg exploration",
    push_pictures: list[dict[str, Any]] | None = None,
    frames: list[str] | None = None,
    run_info: Mapping[str, Any] | None = None,
    step_timing: list[dict[str, Any]] | None = None,
    forces: list[tuple[float, float]] | None = None,
    push_spans: list[tuple[float, float]] | None = None,
    force_limit_N: float | None = None,
    final: Mapping[str, Any] | None = None,
    last_status: Mapping[int, Status] | None = None,
) -> Path:
    """Write ``report.html`` and ``metrics.json`` into ``out_dir``; returns the html path.

    Args:
        out_dir: the run's folder (its ``images/`` hold the recorder's pictures).
        root: the tree, drawn with each node's status now.
        metrics: :func:`compute_metrics`.
        images: the recorder's segmentation pictures (``path``, ``step``, ``at_s``, ``tracks``…).
        pushes: the push events; ``push_pictures``: their before/after pictures.
        transcript: the dialog's turns.
        verdict: why the run ended.
        title: the page's title.
        frames: the camera frames as they came.
        run_info: scene, seed, command, version, date… and ``config``.
        step_timing: :meth:`behaviours.recorder.Recorder.step_timing`.
        forces: ``(seconds since the start, |force| N)``; ``push_spans`` when each push ran;
            ``force_limit_N`` the guard's limit.
        final: ``{"rgb", "gt"}`` of the last frame: (H, W, 3) uint8 and (H, W) int labels
            (``gt`` None without ground truth).
        last_status: each node's status at the last recorded tick
            (:meth:`behaviours.recorder.Recorder.last_status`), drawn when the tree was
            stopped (reset) before the report.
    """
    verdict = worded_verdict(verdict, transcript)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "images").mkdir(exist_ok=True)
    written = {**metrics, "ended": verdict} if verdict else metrics  # the verdict in words
    (out_dir / "metrics.json").write_text(json.dumps(written, indent=2) + "\n", encoding="utf-8")
    result = images[-1]["path"] if images else ""
    seconds = metrics.get("seconds")
    plots = _plots(
        out_dir,
        images,
        push_pictures or [],
        forces or [],
        push_spans or [],
        force_limit_N,
        float(seconds) if isinstance(seconds, (int, float)) else None,
    )
    sections = [
        f"<h1>{html.escape(title)}</h1>",
        f"<p><b>How the run ended:</b> {html.escape(how_it_ended(verdict))}</p>",
        _run_section(run_info or {}),
        _metrics_section(metrics),
        _final_pictures(out_dir, final, result),
        plots,
        _timing_section(step_timing or []),
        _steps_section(images),
        _pushes_section(pushes, push_pictures or []),
        _frames_section(frames or []),
        _dialog_section(transcript),
        _tree_section(out_dir, root, title, verdict, last_status),
    ]
    page = (
        f'<!doctype html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"\n<style>{_STYLE}</style>\n</head><body>\n"
        + "\n".join(part for part in sections if part)
        + "\n</body></html>\n"
    )
    path = out_dir / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
