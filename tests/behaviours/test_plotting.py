"""The plots: each is written, readable, and shows what it is given."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from behaviours.plotting import confident_over_time, plot_roc, wrench_over_time


def _decode(png: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return img


@pytest.mark.slow
def test_roc_gives_each_sets_auc_and_marks_a_one_class_set(tmp_path: Path) -> None:
    y = np.array([0, 0, 0, 1, 1, 1])
    perfect = np.array([0.1, 0.2, 0.3, 0.7, 0.8, 0.9])
    reversed_ = perfect[::-1].copy()
    half = np.array([0.1, 0.8, 0.3, 0.7, 0.2, 0.9])  # 6 of 9 pairs in order
    aucs = plot_roc(
        {
            "perfect": (y, perfect),
            "reversed": (y, reversed_),
            "half": (y, half),
            "one class": (np.zeros(4), np.arange(4.0)),
        },
        tmp_path / "roc.png",
    )
    assert aucs["perfect"] == 1.0 and aucs["reversed"] == 0.0
    assert aucs["half"] == pytest.approx(6 / 9)
    assert aucs["one class"] is None
    assert _decode((tmp_path / "roc.png").read_bytes()).shape[0] > 400


@pytest.mark.slow
def test_roc_of_a_models_held_out_sets(tmp_path: Path) -> None:
    from behaviours.commands.ranker import Examples
    from behaviours.commands.ranker.evaluate import held_out_of_model
    from perception.features import FEATURE_NAMES
    from perception.ranker import Ranker

    rng = np.random.default_rng(3)
    X = rng.normal(size=(160, len(FEATURE_NAMES)))
    y = (X[:, 0] + 0.3 * rng.normal(size=160) > 0).astype(np.int64)
    r = Ranker().fit(X[:80], y[:80])
    r.meta = {"train": {"frames": ["s/0.pcd"]}}
    real = Examples(X[80:], y[80:], np.arange(80) % 2, ["s/0.pcd", "s/1.pcd"])
    scores: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    held = held_out_of_model(r, real, 0, None, None, scores=scores)
    assert list(scores) == ["real"] and len(scores["real"][0]) == held["real"]["n"] == 40
    aucs = plot_roc(scores, tmp_path / "roc.png")
    assert aucs["real"] == pytest.approx(held["real"]["auc"])  # the ranking's AUC, as reported


@pytest.mark.slow
def test_confident_over_time_and_wrench_plots_are_pngs() -> None:
    steps = [
        {"at_s": 1.0, "segments": 3, "confident": []},
        {"at_s": 9.0, "segments": 4, "confident": [1, 2]},
        {"at_s": 20.0, "segments": 4, "confident": [1, 2, 3, 4]},
    ]
    img = _decode(confident_over_time(steps, [7.5, 18.0]))
    b, g, r = (img[:, :, c].astype(int) for c in range(3))
    assert ((r > 200) & (g > 100) & (g < 190) & (b < 80)).any()  # the orange push markers
    img = _decode(wrench_over_time([(0.0, 1.0), (8.0, 12.0), (9.0, 2.0)], [(7.0, 10.0)], 40.0))
    assert img.shape[1] > 500
    _decode(confident_over_time([], []))  # a run with no segmentation still gets a plot


def _legends_hide_no_axes(monkeypatch: pytest.MonkeyPatch, draw: Any) -> int:
    """Draw with ``draw()``; every legend of every figure saved lies outside every axes and
    inside the figure (none cut off at its edges). Returns the number of legends checked."""
    from matplotlib.figure import Figure

    saved: list[Figure] = []
    original = Figure.savefig

    def keep(self: Figure, *args: Any, **kwargs: Any) -> Any:
        saved.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    draw()
    checked = 0
    for fig in saved:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        legends = [*fig.legends, *(a.get_legend() for a in fig.axes if a.get_legend())]
        for leg in legends:
            box = leg.get_window_extent(renderer)
            whole = fig.bbox
            inside = box.x0 >= whole.x0 and box.x1 <= whole.x1 and box.y0 >= whole.y0
            assert inside and box.y1 <= whole.y1, (leg.get_texts()[0].get_text(), box, whole)
            for ax in fig.axes:
                inner = ax.get_window_extent(renderer).shrunk(0.999, 0.999)
                assert not box.overlaps(inner), (leg.get_texts()[0].get_text(), ax.get_title())
            checked += 1
        _no_text_cut_nor_fractional_count(fig, renderer)
    return checked


def _no_text_cut_nor_fractional_count(fig: Any, renderer: Any) -> None:
    """Every title, suptitle and axis label of ``fig`` lies inside the figure; an axis
    labelled "(count)" has whole-number ticks; every axes spans at least half its column."""
    whole = fig.bbox
    texts = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
    for t in texts:
        if not t.get_text():
            continue
        box = t.get_window_extent(renderer)
        assert box.x0 >= whole.x0 - 1 and box.x1 <= whole.x1 + 1, ("cut", t.get_text())
        assert box.y0 >= whole.y0 - 1 and box.y1 <= whole.y1 + 1, ("cut", t.get_text())
    columns = max(len({round(a.get_position().x0, 2) for a in fig.axes}), 1)
    for ax in fig.axes:
        for axis, lo_hi in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            if "(count)" not in axis.label.get_text():
                continue
            lo, hi = sorted(lo_hi)
            ticks = [v for v in axis.get_ticklocs() if lo <= v <= hi]
            assert ticks and all(float(v).is_integer() for v in ticks), (axis.label, ticks)
        width = ax.get_window_extent(renderer).width
        assert width >= 0.5 * whole.width / columns, ("squeezed", ax.get_title(), width)


@pytest.mark.slow
def test_no_legend_hides_data(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from types import SimpleNamespace

    from behaviours.plotting import plot_after_push, plot_fig6

    steps = [{"at_s": float(t), "segments": 6, "confident": list(range(t % 7))} for t in range(9)]
    per_push = [
        SimpleNamespace(push=k, segmentation_ratio=0.9, false_positive_rate=0.5, n=4)
        for k in (1, 2, 3)
    ]
    rows = [
        {"pushes": k, "segmented_share": 0.5, "overlap_f": 0.6, "scenes_pushing": 2} for k in (0, 1)
    ]
    total = {"after_push": rows, "objects": 6, "scenes": 2, "scenes_failed": 0}
    scene = {"error": None, "pushes": 1, "segmented": 2, "objects": 3, "overlap_f": 0.7}
    y = np.array([0, 1, 0, 1])

    from behaviours.commands.ranker.evaluate import plot_reliability

    def held_out(auc: float | None) -> dict[str, Any]:  # as held_out_of_model gives it
        bins = [{"mean_predicted": m, "observed": o, "n": 5} for m, o in ((0.2, 0.1), (0.8, 0.9))]
        cands = {
            "isotonic": {"bins": bins, "ece": 0.1},
            "training-cv platt": {"bins": bins, "ece": 0.2},
        }
        return {
            "candidates": cands,
            "map": "isotonic",
            "n_bins": 2,
            "binning": "equal-count",
            "auc": auc,
            "n": 10,
            "n_wrong": 5,
            "ece_floor": 0.05,
        }

    def draw() -> None:
        plot_reliability({"twin": held_out(0.9), "real": held_out(None)}, tmp_path / "rel.png", "t")
        confident_over_time(steps, [2.0, 5.0])
        wrench_over_time([(0.0, 1.0), (3.0, 30.0)], [(2.0, 4.0)], 40.0)
        plot_roc({"a": (y, np.array([0.1, 0.9, 0.2, 0.8]))}, tmp_path / "roc.png")
        plot_fig6(per_push, tmp_path / "fig6.png")
        plot_after_push([scene, dict(scene)], total, tmp_path / "after.png")

    assert _legends_hide_no_axes(monkeypatch, draw) == 7  # the reliability diagram's two
