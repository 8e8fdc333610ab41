"""Plots of runs and evaluations, drawn with matplotlib (Agg, no display needed).

Every plot has labelled axes with units, a legend and its sample counts. matplotlib is
imported when a plot is drawn, so that importing this module (and the command line) stays
fast.

- :func:`plot_fig6` — ``interseg eval push``: segmentation ratio and false-positive rate
  after each push (the paper's Fig. 6).
- :func:`plot_after_push` — ``interseg eval explore``: objects segmented and overlap F
  against pushes spent.
- :func:`plot_roc` — ``interseg ranker eval``: ROC curves of held-out sets.
- :func:`confident_over_time` — the report: segments and confident segments after each step.
- :func:`wrench_over_time` — the report: the measured force during the run, pushes marked.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bus.wording import counted

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def new_figure(width_in: float, height_in: float) -> Figure:
    """A matplotlib figure on the Agg canvas (no display, no global pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def legend_outside(fig: Figure, handles: Sequence[Any] | None = None, ncol: int = 2) -> None:
    """The figure's legend under its axes, outside them, so that it hides no data (the
    figure's constrained layout makes room for it), in at most ``ncol`` columns: fewer when
    the labels would not fit the figure's width (a legend cut off at the edges)."""
    kw: dict[str, Any] = {} if handles is None else {"handles": list(handles)}
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]  # Agg's
    for n in range(max(1, ncol), 0, -1):
        leg = fig.legend(loc="outside lower center", ncol=n, fontsize=8, **kw)
        if n == 1:
            return
        # centred under the axes, it fits when it is no wider than the figure: its width
        # needs only its texts measured, not the whole figure drawn and laid out
        if leg.get_window_extent(renderer).width <= fig.bbox.width:
            return
        leg.remove()


def save(fig: Figure, path: Path, dpi: int = 120) -> None:
    """Write ``fig`` to ``path`` (its format from the suffix), making the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)


def png_bytes(fig: Figure, dpi: int = 110) -> bytes:
    """``fig`` as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def plot_fig6(
    per_push: Sequence[Any],
    path: Path,
    title: str = "",
    x_label: str = "push (count); n: objects pushed that many times",
) -> None:
    """The paper's Fig. 6: mean segmentation ratio and false-positive rate after each push.

    Args:
        per_push: points with ``push`` (from 1), ``segmentation_ratio``,
            ``false_positive_rate`` (0–1) and ``n`` (objects that had that many pushes).
        path: the image file (``.png``, ``.svg``…).
        title: above the plot (default: the objects counted).
        x_label: the x axis' label.
    """
    fig = new_figure(6.4, 4.2)
    ax = fig.subplots()
    ks = [int(p.push) for p in per_push]
    ns = [int(getattr(p, "n", 0)) for p in per_push]
    ax.plot(
        ks,
        [p.segmentation_ratio for p in per_push],
        "o-",
        color="tab:red",
        label="segmentation ratio (share of the object's points found)",
    )
    ax.plot(
        ks,
        [p.false_positive_rate for p in per_push],
        "s--",
        color="tab:green",
        label="false-positive rate (share of the segment not on the object)",
    )
    ax.set_xlabel(x_label)
    ax.set_ylabel("mean over objects (0–1)")
    ax.set_ylim(-0.02, 1.02)
    if ks:
        ticks = dict(zip(ks, ns, strict=True))  # a push drawn twice: its last count
        ax.set_xticks(list(ticks), [f"{k}\nn={n}" for k, n in ticks.items()])
    ax.grid(alpha=0.3)
    legend_outside(fig)
    most = max(ns, default=0)
    ax.set_title(title or f"interseg eval push: Fig. 6 over {most} pushed objects", fontsize=10)
    save(fig, path)


def plot_roc(
    sets: Mapping[str, tuple[np.ndarray, np.ndarray]], path: Path, title: str = ""
) -> dict[str, float | None]:
    """ROC curves: the true-positive rate (wrong segments caught) against the false-positive
    rate (correct segments flagged), one curve per set, its AUC and counts in the legend.

    Args:
        sets: name → ``(y, p)``: (S,) labels (1 = wrong) and (S,) predicted ``p_wrong``.
        path: the image file.
        title: above the plot.

    Returns:
        each set's AUC (None: one class only, no curve).
    """
    from sklearn.metrics import roc_auc_score, roc_curve

    aucs: dict[str, float | None] = {}
    fig = new_figure(5.2, 5.0)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], ":", color="grey", label="chance (AUC 0.5)")
    for name, (y, p) in sets.items():
        y = np.asarray(y).astype(int)
        n_wrong = int(y.sum())
        counts = f"{counted(len(y), 'segment')}, {n_wrong} wrong"
        if n_wrong == 0 or n_wrong == len(y):
            ax.plot([], [], " ", label=f"{name}: {counts} (no curve: one class only)")
            aucs[name] = None
            continue
        fpr, tpr, _ = roc_curve(y, np.asarray(p, dtype=float))
        auc = aucs[name] = float(roc_auc_score(y, p))
        ax.plot(fpr, tpr, "-", drawstyle="steps-post", label=f"{name}: AUC {auc:.3f} ({counts})")
    ax.set_xlabel("false-positive rate: correct segments flagged as wrong (0–1)")
    ax.set_ylabel("true-positive rate: wrong segments caught (0–1)")
    ax.set_xlim(-0.01, 1.01)
    ax.set_ylim(-0.01, 1.01)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    legend_outside(fig)
    ax.set_title(title or "ranker ROC", fontsize=10)
    save(fig, path)
    return aucs


def confident_over_time(
    steps: Sequence[Mapping[str, Any]], pushes_s: Sequence[float], run_s: float | None = None
) -> bytes:
    """Segments and confident segments after each segmentation step of a run, against the
    run's time, pushes marked; a PNG.

    Args:
        steps: one per segmentation picture: ``at_s`` (seconds since the run began),
            ``segments`` (count) and ``confident`` (the confident segments' ids).
        pushes_s: when each push was analysed, seconds since the run began.
        run_s: how long the run took (the time axis' end; default: the last step).
    """
    from matplotlib.ticker import MaxNLocator

    fig = new_figure(6.4, 3.4)
    ax = fig.subplots()
    t = [float(s.get("at_s", 0.0)) for s in steps]
    ax.step(
        t,
        [int(s["segments"]) for s in steps],
        "-",
        where="post",
        color="tab:grey",
        label="segments",
    )
    ax.step(
        t,
        [len(s["confident"]) for s in steps],
        "-",
        where="post",
        color="tab:blue",
        linewidth=2,
        label="confident segments",
    )
    ax.plot(t, [len(s["confident"]) for s in steps], "o", color="tab:blue", markersize=4)
    for k, ts in enumerate(pushes_s):
        ax.axvline(
            ts,
            color="tab:orange",
            alpha=0.6,
            linestyle="--",
            label="push analysed" if k == 0 else None,
        )
    ax.set_xlabel(
        f"time since the run began (s); {counted(len(steps), 'step')}, "
        f"{counted(len(pushes_s), 'push')}"
    )
    ax.set_ylabel("segments (count)")
    ax.set_xlim(0, run_s or max(t, default=1.0) * 1.02)
    # whole counts from 0: at least 0–1, so a run with no segment draws no fractional ticks
    ax.set_ylim(0, max([1, *(int(s["segments"]) for s in steps)]) + 0.5)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(alpha=0.3)
    legend_outside(fig)
    ax.set_title("segments confident over time", fontsize=10)
    return png_bytes(fig)


def wrench_over_time(
    samples: Sequence[tuple[float, float]],
    pushes: Sequence[tuple[float, float]],
    limit_N: float,
    run_s: float | None = None,
) -> bytes:
    """The force the wrist sensor measured during a run, pushes shaded; a PNG.

    Args:
        samples: ``(seconds since the run began, |force| in newtons)``.
        pushes: ``(start, end)`` of each push, seconds since the run began.
        limit_N: the guard's limit, drawn as a line.
        run_s: how long the run took (the time axis' end; default: the last reading).
    """
    fig = new_figure(6.4, 3.0)
    ax = fig.subplots()
    if samples:
        ts, fs = zip(*samples, strict=True)
        ax.plot(ts, fs, "-", color="tab:purple", linewidth=1, label="|force| measured")
    for k, (a, b) in enumerate(pushes):
        ax.axvspan(a, b, color="tab:orange", alpha=0.15, label="push" if k == 0 else None)
    ax.axhline(limit_N, color="tab:red", linestyle=":", label=f"guard limit {limit_N:g} N")
    ax.set_xlabel(
        f"time since the run began (s); {counted(len(samples), 'reading')}, "
        f"{counted(len(pushes), 'push')}"
    )
    ax.set_ylabel("|force| (N)")
    last = max([t for t, _ in samples] + [b for _, b in pushes], default=1.0)
    ax.set_xlim(0, run_s or last * 1.02)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    legend_outside(fig)
    ax.set_title("wrench during the run", fontsize=10)
    return png_bytes(fig)


def _spent(scene: dict[str, Any]) -> int:
    """The pushes a scene spent, as the after-push lines count them: its push attempts (the
    budget's count; ``pushes`` in a record without them)."""
    n = scene.get("push_attempts")
    return int(scene["pushes"] if n is None else n)


def plot_after_push(
    scenes: list[dict[str, Any]], total: dict[str, Any], path: Path, segmented_f: float = 0.75
) -> None:
    """Objects segmented (%, left axis) and mean overlap F (right axis) against pushes spent:
    lines for the scenes' means after each push, dots for each scene's end; ``segmented_f``
    is the F an object needed (for the legend)."""
    done = [s for s in scenes if s.get("error") is None]
    rows = total["after_push"]
    fig = new_figure(7.5, 4.8)
    ax = fig.subplots()
    ax_f = ax.twinx()
    ks = [r["pushes"] for r in rows]
    h: list[Any] = [
        *ax.plot(
            ks,
            [100 * r["segmented_share"] for r in rows],
            "o-",
            color="tab:blue",
            label=f"objects segmented (F ≥ {segmented_f:g}), all scenes",
        ),
        *ax_f.plot(
            ks,
            [r["overlap_f"] for r in rows],
            "s--",
            color="tab:orange",
            label="mean overlap F, all scenes",
        ),
    ]
    if done:
        jitter = np.linspace(-0.08, 0.08, len(done)) if len(done) > 1 else np.zeros(1)
        h.append(
            ax.scatter(
                [_spent(s) + j for s, j in zip(done, jitter, strict=True)],
                [100 * s["segmented"] / s["objects"] if s["objects"] else 0 for s in done],
                marker="o",
                facecolors="none",
                edgecolors="tab:blue",
                alpha=0.6,
                label="one scene at its end: segmented",
            )
        )
        h.append(
            ax_f.scatter(
                [_spent(s) + j for s, j in zip(done, jitter, strict=True)],
                [s["overlap_f"] for s in done],
                marker="x",
                color="tab:orange",
                alpha=0.6,
                label="one scene at its end: overlap F",
            )
        )
    ax.set_xlabel("pushes spent (count); n: scenes that spent at least that many")
    ax.set_ylabel(f"objects segmented (% of {total['objects']})")
    ax_f.set_ylabel("overlap F (0–1)")
    ax.set_ylim(0, 105)
    ax_f.set_ylim(0, 1.05)
    ax.set_xticks(ks or [0], [f"{r['pushes']}\nn={r['scenes_pushing']}" for r in rows] or ["0"])
    ax.grid(alpha=0.3)
    ax.set_title(
        f"interseg eval explore: {counted(int(total['scenes']), 'scene')} "
        f"({total['scenes_failed']} failed), {counted(int(total['objects']), 'object')}",
        fontsize=10,
    )
    legend_outside(fig, h)
    save(fig, path)
