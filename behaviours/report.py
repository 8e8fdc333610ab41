"""The report of a run: ``report.html`` (segmentation after each step, pushes, dialog, the tree,
metrics) and ``metrics.json``.

``metrics.json`` holds at least ``{"objects": n, "segmented": k, "overlap_f": f, "pushes": p,
"questions": q, "seconds": s}``: an object counts as segmented when the segment matched to it
(Hungarian matching on overlap F, :mod:`perception.metrics`) has overlap F ≥ 0.75 on the final
frame's ground-truth labels.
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

from perception.metrics import contingency, evaluate, match

log = logging.getLogger(__name__)


def object_scores(pred: np.ndarray, gt: np.ndarray, min_pixels: int = 50) -> dict[int, float]:
    """Overlap F of every ground-truth object with its matched segment.

    Args:
        pred: (H, W) integer segments, 0 = none.
        gt: (H, W) integer objects, 0 = none.
        min_pixels: objects with fewer visible pixels are left out (hidden objects).

    Returns:
        ``{object id: F}`` (0 for an object no segment was matched to).
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    pairs = match(pred, gt)
    g_size = table.sum(axis=1)
    p_size = table.sum(axis=0)
    out: dict[int, float] = {}
    for i, g in enumerate(gt_ids):
        if g == 0 or g_size[i] < min_pixels:
            continue
        s = pairs.get(int(g))
        if s is None:
            out[int(g)] = 0.0
            continue
        j = int(np.searchsorted(pred_ids, s))
        out[int(g)] = float(2.0 * table[i, j] / (g_size[i] + p_size[j]))
    return out


def fig6_point(pred: np.ndarray, gt: np.ndarray, min_pixels: int = 50) -> dict[str, Any]:
    """The paper's Fig. 6 measures of one segmentation against the ground truth, averaged
    over the visible objects: the segmentation ratio (share of an object's pixels in the
    segment matched to it, 0 when none is) and the false-positive rate (share of that
    segment's pixels not on the object; objects without a segment left out).

    Args:
        pred: (H, W) integer segments, 0 = none.
        gt: (H, W) integer objects, 0 = none, same shape.
        min_pixels: objects with fewer visible pixels are left out (hidden objects).

    Returns:
        ``{"segmentation_ratio", "false_positive_rate", "n"}`` (``n``: objects counted;
        the rates are None when it is 0).
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    pairs = match(pred, gt)
    g_size = table.sum(axis=1)
    p_size = table.sum(axis=0)
    ratios, fps = [], []
    for i, g in enumerate(gt_ids):
        if g == 0 or g_size[i] < min_pixels:
            continue
        s = pairs.get(int(g))
        if s is None:
            ratios.append(0.0)
            continue
        j = int(np.searchsorted(pred_ids, s))
        ratios.append(float(table[i, j] / g_size[i]))
        fps.append(float(1.0 - table[i, j] / p_size[j]))
    return {
        "segmentation_ratio": round(float(np.mean(ratios)), 4) if ratios else None,
        "false_positive_rate": round(float(np.mean(fps)), 4) if fps else None,
        "n": len(ratios),
    }


def compute_metrics(
    labels: np.ndarray | None,
    gt: np.ndarray | None,
    pushes: int,
    questions: int,
    seconds: float,
    n_objects: int | None = None,
    segmented_f: float = 0.75,
) -> dict[str, Any]:
    """The run's metrics (see the module docstring); ground truth may be missing (real runs).

    Args:
        labels: (H, W) final segmentation.
        gt: (H, W) ground-truth object labels of the same frame (``None``: unknown).
        pushes, questions, seconds: what the run spent.
        n_objects: objects in the scene (default: those visible in ``gt``); invisible ones
            count as not segmented.
        segmented_f: the F an object's segment needs.
    """
    out: dict[str, Any] = {
        "pushes": int(pushes),
        "questions": int(questions),
        "seconds": round(float(seconds), 2),
    }
    if labels is None or gt is None or labels.shape != gt.shape:
        out.update(
            {
                "objects": n_objects,
                "segmented": None,
                "overlap_f": None,
                "ground_truth": False,
                "segments": None if labels is None else int(len(np.unique(labels)) - 1),
            }
        )
        return out
    gt = np.asarray(gt).astype(np.int64)
    pred = np.asarray(labels).astype(np.int64)
    scores = object_scores(pred, gt)
    m = evaluate(pred, np.where(np.isin(gt, list(scores)), gt, 0))
    n = len(scores) if n_objects is None else max(int(n_objects), len(scores))
    out.update(
        {
            "objects": n,
            "segmented": int(sum(1 for f in scores.values() if f >= segmented_f)),
            "overlap_f": round(m.overlap_f, 4),
            "overlap_p": round(m.overlap_p, 4),
            "overlap_r": round(m.overlap_r, 4),
            "boundary_f": round(m.boundary_f, 4),
            "point_accuracy": round(m.point_accuracy, 4),
            "per_object_f": {str(k): round(v, 4) for k, v in sorted(scores.items())},
            "segments": len([i for i in np.unique(pred) if i > 0]),
            "ground_truth": True,
        }
    )
    return out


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
    cfg: Any, scene: str | None = None, seed: int | None = None, argv: list[str] | None = None
) -> dict[str, Any]:
    """What the report says the run was: the command, scene, seed, version, date (UTC) and
    the whole configuration (``cfg``, a dataclass; push defaults not yet built are shown as
    ``"defaults"``)."""
    from behaviours.recorder import summarise

    args = sys.argv[1:] if argv is None else argv
    return {
        "command": "interseg " + " ".join(shlex.quote(a) for a in args),
        "scene": scene if scene is not None else "not known to this process (--no-embedded)",
        "seed": seed if seed is not None else "",
        "version": version(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "config": summarise(cfg),
    }


def tree_title(title: str, final: bool) -> str:
    """The tree drawing's title: ``final`` once the run has ended, else what it is."""
    when = "final status" if final else "status while the report was written"
    return f"interseg: the behaviour tree of this run ({title}), {when}"


def redraw_final_tree(root: py_trees.behaviour.Behaviour, out_dir: Path, title: str) -> None:
    """Redraw ``tree.svg`` with each node's status after the run ended (the report drew it
    from inside the run, while its own step ran)."""
    if (out_dir / "tree.svg").exists():
        tree_image(root, out_dir, tree_title(title, final=True))


def tree_image(
    root: py_trees.behaviour.Behaviour, out_dir: Path, title: str = "interseg: the behaviour tree"
) -> str:
    """Draw the tree as ``tree.svg`` (graphviz), each node filled by its status now; returns
    its name, or "" without graphviz."""
    from behaviours.tree_drawing import dot_tree, walk

    if shutil.which("dot") is None:
        return ""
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
        data = plotting.confident_over_time([im for im in images if "at_s" in im], times, run_s)
        (out_dir / "images" / "confident_over_time.png").write_bytes(data)
        parts.append(
            '<img src="images/confident_over_time.png" alt="segments confident over time">'
        )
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
        if forces or force_limit_N is not None:
            data = plotting.wrench_over_time(forces, push_spans, force_limit_N or 0.0, run_s)
            (out_dir / "images" / "wrench.png").write_bytes(data)
            parts.append('<img src="images/wrench.png" alt="the wrench during the run">')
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
) -> Path:
    """Write ``report.html`` and ``metrics.json`` into ``out_dir``; returns the html path.

    Args:
        out_dir: the run's folder (its ``images/`` hold the recorder's pictures).
        root: the tree, drawn with each node's status now.
        metrics: :func:`compute_metrics`.
        images: the recorder's segmentation pictures (``path``, ``step``, ``at_s``,
            ``tracks``…).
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
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "images").mkdir(exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    # drawn from inside the run (the root still running, this step writing); the run redraws
    # it when it has ended (redraw_final_tree)
    tree_svg = tree_image(root, out_dir, tree_title(title, final=False))
    ascii_tree = py_trees.display.ascii_tree(root, show_status=True)
    m_rows = [{"metric": k, "value": v} for k, v in metrics.items() if k != "per_object_f"]
    steps = "".join(
        f'<figure><img src="{html.escape(im["path"])}" width="480">'
        f"<figcaption>step {im['step']} ({html.escape(str(im['source']))})"
        f"{', at ' + _seconds(im.get('at_s')) if 'at_s' in im else ''}: "
        f"{im['segments']} segments, confident {im['confident']}</figcaption></figure>"
        for im in images
    )
    pairs = "".join(
        f'<div><figure><img src="{html.escape(str(p["before"]))}" width="400">'
        f"<figcaption>push {p['push']} before</figcaption></figure>"
        f'<figure><img src="{html.escape(str(p["after"]))}" width="400">'
        f"<figcaption>after: {html.escape(str(p.get('target', '')))}"
        f"{' moved' if p.get('moved') else ' did not move'}"
        f"{_metres(p.get('motion_m'))}"
        "</figcaption></figure></div>"
        for p in push_pictures or []
    )
    looks = "".join(
        f'<figure><img src="{html.escape(f)}" width="320"><figcaption>{html.escape(f)}'
        "</figcaption></figure>"
        for f in frames or []
    )
    per_obj = metrics.get("per_object_f") or {}
    obj_rows = [{"object": k, "F": v, "segmented": v >= 0.75} for k, v in per_obj.items()]
    talk = "".join(
        f"<p><b>{html.escape(str(t.get('speaker')))}:</b> {html.escape(str(t.get('text') or ''))}"
        f" <i>{html.escape(str(t.get('act')))} {html.escape(json.dumps(t.get('args', {})))}</i></p>"
        for t in transcript
    )
    timing = (
        "<h2>Time per step</h2><p>Each step that ran over ticks: from the tick it started "
        "to the tick it ended.</p>"
        + _table(step_timing, ["step", "runs", "total_s", "mean_s", "max_s"])
        if step_timing
        else ""
    )
    tree_html = (
        f'<div class="tree"><img src="{tree_svg}" alt="the behaviour tree, coloured by each '
        "node's final status\"></div>"
        if tree_svg
        else ""
    )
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
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 8px}}
figure{{display:inline-block;margin:4px}}pre{{background:#f4f4f4;padding:8px}}
.tree{{overflow-x:auto;border:1px solid #ccc}}.tree img{{max-width:none}}</style>
</head><body>
<h1>{html.escape(title)}</h1>
<p><b>Verdict:</b> {html.escape(verdict or "finished")}</p>
{_run_section(run_info or {})}
<h2>Metrics against the twin's ground truth</h2>{_table(m_rows, ["metric", "value"])}
{_table(obj_rows, ["object", "F", "segmented"]) if obj_rows else ""}
{_final_pictures(out_dir, final, result)}
{plots}
{timing}
<h2>Segmentation after each step</h2>
<p>Segments are tinted and numbered; * and a thick outline mark confident segments, a white
outline what moved in the last push.</p>{steps or "<p>no segmentation</p>"}
{_tracks_table(images)}
<h2>Pushes</h2>
{
        _table(
            pushes,
            ["target_name", "status", "reason", "arm", "vector_m", "moved", "motion_m", "analysis"],
        )
        if pushes
        else "<p>no push</p>"
    }
{pairs}
{f"<h2>Camera frames as they came</h2>{looks}" if looks else ""}
<h2>Dialog</h2>{talk or "<p>no dialog</p>"}
<h2>The tree, coloured by each node's final status</h2>{tree_html}
<details><summary>final status as text</summary><pre>{html.escape(ascii_tree)}</pre></details>
</body></html>
"""
    path = out_dir / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
