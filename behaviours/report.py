"""The report of a run: ``report.html`` (segmentation after each step, pushes, dialog, the tree,
metrics) and ``metrics.json``.

``metrics.json`` holds at least ``{"objects": n, "segmented": k, "overlap_f": f, "pushes": p,
"questions": q, "seconds": s}``: an object counts as segmented when the segment matched to it
(Hungarian matching on overlap F, :mod:`perception.metrics`) has overlap F ≥ 0.75 on the final
frame's ground-truth labels.
"""

from __future__ import annotations

import html
import json
import logging
import shutil
import subprocess
from pathlib import Path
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


def tree_image(root: py_trees.behaviour.Behaviour, out_dir: Path) -> str:
    """Draw the tree as ``tree.svg`` (graphviz); returns its name, or "" without graphviz."""
    if shutil.which("dot") is None:
        return ""
    try:
        dot = py_trees.display.dot_tree(root)
        svg = subprocess.run(
            ["dot", "-Tsvg"],
            input=dot.to_string().encode(),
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
) -> Path:
    """Write ``report.html`` and ``metrics.json`` into ``out_dir``; returns the html path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    tree_svg = tree_image(root, out_dir)
    ascii_tree = py_trees.display.ascii_tree(root, show_status=True)
    m_rows = [{"metric": k, "value": v} for k, v in metrics.items() if k != "per_object_f"]
    steps = "".join(
        f'<figure><img src="{html.escape(im["path"])}" width="480">'
        f"<figcaption>step {im['step']} ({html.escape(str(im['source']))}): "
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
    tree_html = f'<img src="{tree_svg}" style="max-width:100%">' if tree_svg else ""
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1200px}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 8px}}
figure{{display:inline-block;margin:4px}}pre{{background:#f4f4f4;padding:8px}}</style>
</head><body>
<h1>{html.escape(title)}</h1>
<p><b>Verdict:</b> {html.escape(verdict or "finished")}</p>
<h2>Metrics against the twin's ground truth</h2>{_table(m_rows, ["metric", "value"])}
{_table(obj_rows, ["object", "F", "segmented"]) if obj_rows else ""}
<h2>Segmentation after each step</h2>
<p>Segments are tinted and numbered; * and a thick outline mark confident segments, a white
outline what moved in the last push.</p>{steps or "<p>no segmentation</p>"}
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
<h2>The tree</h2>{tree_html}
<details><summary>final status</summary><pre>{html.escape(ascii_tree)}</pre></details>
</body></html>
"""
    path = out_dir / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
