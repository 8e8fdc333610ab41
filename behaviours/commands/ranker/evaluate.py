"""``interseg ranker eval``: how well the segment-uncertainty ranker ranks and is calibrated.

Three measurements (see :mod:`behaviours.commands.ranker` for where the examples come from):

- the paper's protocol: ROC AUC over 5 random splits (``--splits``) of DATA, 50 training
  examples (``--train``; 25 wrong and 25 correct as in the paper, ``--unbalanced`` draws
  them at random), the rest for testing; ``C`` and ``gamma`` chosen by cross-validation on
  the 50 alone (``--no-tune``: the defaults). With ``--twin N`` also train on the segments
  of N random twin scenes and test on the real ones, the twin features first given the
  real ones' per-feature mean and spread (:func:`perception.ranker_examples.align_moments`, no
  labels used): the twin's flat colours and small objects put its hue entropy and sizes
  far outside the real range;
- leave-category-out (``--by category``): for every scene category of DATA
  (:func:`perception.categories.scene_category`: mOSD boxes, stacked, occluded, cylinders,
  cluttered; other data by its folder) a ranker trained on the other categories (and
  ``--twin N`` twin scenes) and calibrated on its out-of-fold decision values with each of
  those categories left out in turn, tested on the held-out category: ROC AUC, expected
  calibration error and reliability bins per category, for all held-out categories pooled,
  and (``--held-out-twin N``) on twin scenes no ranker trained on; the reliability diagrams
  go to ``FILE.by-category.png`` beside ``--plot`` / ``--json``;
- a model's held-out figures (``--model``, default the shipped one): ROC AUC, ECE and
  reliability bins on the frames of DATA it never used and on twin scenes from a seed range
  it never used, with a reliability diagram (``--plot FILE.png``).

``--json FILE`` writes ``{"auc": a, "splits": [...], "held_out": {"real": {...}, "twin":
{...}}, ...}`` (``"twin": {...}`` with ``--twin``, ``"by_category": {...}`` with ``--by``).

Over 500 lines because its three measurements (the paper's protocol, twin to real, leave one
category out) and the reliability diagram are read together in one report and share their
splits and figures.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from behaviours.commands.ranker import (
    TWIN_RANGE_SIZE,
    Examples,
    Settings,
    collect_examples,
    twin_block,
    twin_cache,
    twin_examples,
    used_frames,
    used_twin_seeds,
)
from bus.errors import InputError

if TYPE_CHECKING:
    from perception.ranker import Ranker


def split_aucs(
    X: np.ndarray,
    y: np.ndarray,
    n_splits: int = 5,
    n_train: int = 50,
    seed: int = 0,
    balanced: bool = True,
    tune: bool = True,
) -> list[dict[str, Any]]:
    """ROC AUC over random splits: ``n_train`` examples to train, the rest to test.

    Args:
        X: (S, F) features; y: (S,) labels, 1 = wrong.
        n_splits: number of random splits.
        n_train: training examples per split.
        seed: random seed of the splits.
        balanced: draw half the training examples from each class (the paper's 25 + 25);
            otherwise at random (redrawn until both classes are in train and test).
        tune: choose ``C`` and ``gamma`` by cross-validation on each training set alone.
    """
    from sklearn.metrics import roc_auc_score

    from perception.ranker import Ranker

    half = n_train // 2
    if len(y) <= n_train or len(np.unique(y)) < 2:
        raise InputError(f"need more than {n_train} examples of both classes, got {len(y)}")
    if balanced and min(int(y.sum()), int(len(y) - y.sum())) <= half:
        raise InputError(
            f"need more than {half} examples of each class, got {int(y.sum())} wrong and "
            f"{int(len(y) - y.sum())} correct"
        )
    rng = np.random.default_rng(seed)
    out: list[dict[str, Any]] = []
    while len(out) < n_splits:
        if balanced:
            tr = np.concatenate(
                [
                    rng.choice(np.flatnonzero(y == 1), half, replace=False),
                    rng.choice(np.flatnonzero(y == 0), n_train - half, replace=False),
                ]
            )
        else:
            tr = rng.permutation(len(y))[:n_train]
        te = np.setdiff1d(np.arange(len(y)), tr)
        if len(np.unique(y[tr])) < 2 or len(np.unique(y[te])) < 2:
            continue
        ranker = Ranker(tune=tune).fit(X[tr], y[tr])
        p = ranker.decision_function(X[te])
        out.append(
            {
                "auc": float(roc_auc_score(y[te], p)),
                "n_train": len(tr),
                "n_test": len(te),
                "n_wrong_test": int(y[te].sum()),
                "C": float(ranker.C),
                "gamma": ranker.gamma,
            }
        )
    return out


def held_out_line(name: str, fig: dict[str, Any]) -> str:
    """One held-out set's figures (:func:`perception.ranker.held_out_figures`) as a printed
    line: segments, ROC AUC, ECE with its map and the others, the perfect ranker's floor
    and the bins (shared by ``ranker train`` and ``ranker eval``)."""
    auc = "n/a" if fig["auc"] is None else format(fig["auc"], ".3f")
    counts = sorted({b["n"] for b in fig["bins"]})
    per_bin = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    others = ", ".join(
        f"{k} {v['ece']:.3f}" for k, v in fig["candidates"].items() if k != fig["map"]
    )
    return (
        f"held-out {name}: {fig['n']} segments ({fig['n_wrong']} wrong), ROC AUC {auc}, "
        f"ECE {fig['ece']:.3f} ({fig['map']} map"
        + (f"; other map: {others}" if others else "")
        + f"; a perfectly calibrated ranker would show {fig['ece_floor']:.3f} on as many), "
        f"{len(fig['bins'])} {fig['binning']} bins of {per_bin} segments"
    )


def recorded_calibration(meta: dict[str, Any]) -> str:
    """The held-out ECE and case count a model's metadata records per set, or "none"."""
    held = meta.get("held_out")
    if not isinstance(held, dict) or not held:
        return "none"
    parts = []
    for name, fig in sorted(held.items()):
        ece, n = (fig.get("ece"), fig.get("n")) if isinstance(fig, dict) else (None, None)
        ok = isinstance(ece, (int, float)) and isinstance(n, int)
        parts.append(f"{name} ECE {ece:.3f} on {n}" if ok else f"{name} unreadable")
    return ", ".join(parts)


def _source(fig: dict[str, Any]) -> str:
    """Where a held-out set came from, for a diagram's title: its frames or twin seeds."""
    data = fig.get("data", {})
    if data.get("frames"):
        return f" of {len(data['frames'])} frames"
    twin = data.get("twin")
    if twin:
        lo = int(twin["seed"]) * TWIN_RANGE_SIZE + int(twin.get("first", 0))
        return f" of twin scenes {lo}–{lo + int(twin['scenes']) - 1}"
    return ""


def plot_reliability(sets: dict[str, dict[str, Any]], path: Path, title: str) -> None:
    """Reliability diagram of each held-out set (a column each), every map of the model.

    Top: observed fraction of wrong segments against mean predicted ``p_wrong`` per bin, with
    the diagonal of perfect calibration; bottom: how many segments each bin holds.
    """
    import textwrap

    from matplotlib.ticker import MaxNLocator

    from behaviours.plotting import new_figure, save

    names = list(sets) or ["none"]
    fig = new_figure(5.6 * len(names), 8.4)
    axes = fig.subplots(2, len(names), squeeze=False, height_ratios=[3, 1], sharex="col")
    styles = {
        "training-cv": ("s--", "tab:orange"),
        "calibration-split": ("o-", "tab:blue"),
        "out-of-fold": ("o-", "tab:blue"),
    }
    for col, name in enumerate(names):
        ax, ax_n = axes[0][col], axes[1][col]
        if name not in sets:
            ax.text(0.5, 0.5, "no held-out set", ha="center", va="center")
            continue
        s = sets[name]
        ax.plot([0, 1], [0, 1], ":", color="grey", label="perfect calibration")
        width = 0.8 / max(len(s["candidates"]), 1) / max(s["n_bins"], 1)
        for k, (sig, cand) in enumerate(s["candidates"].items()):
            style, colour = styles.get(sig.split(" ")[0], ("^-", "tab:green"))
            bins = cand["bins"]
            mark = " (ranks with it)" if sig == s["map"] else ""
            ax.plot(
                [b["mean_predicted"] for b in bins],
                [b["observed"] for b in bins],
                style,
                color=colour,
                label=f"{sig}{mark}: ECE {cand['ece']:.3f}",
            )
            ax_n.bar(
                [b["mean_predicted"] + (k - 0.5) * width for b in bins],
                [b["n"] for b in bins],
                width=width,
                color=colour,
                alpha=0.7,
                label=f"{sig}",
            )
        auc = "n/a" if s["auc"] is None else format(s["auc"], ".3f")
        head = f"held-out {name}: {s['n']} segments ({s['n_wrong']} wrong){_source(s)}, "
        head += f"ROC AUC {auc}"
        floor = (
            f"{s['n_bins']} {s['binning']} bins; a perfectly calibrated ranker would "
            f"show ECE {s['ece_floor']:.3f}"
        )
        # wrapped to the column's width (about 60 characters at 9 pt): never cut at its edges
        ax.set_title("\n".join(textwrap.wrap(head, 60) + textwrap.wrap(floor, 60)), fontsize=9)
        ax.set_ylabel("observed fraction wrong in the bin (0–1)")
        ax.set_xlim(-0.02, 1.02)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax_n.set_xlabel("predicted probability of a wrong segment, p_wrong (0–1)")
        ax_n.set_ylabel("segments per bin (count)")
        ax_n.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts: whole ticks
        ax_n.grid(alpha=0.3)
        # under the column's axes, one entry a line (the constrained layout makes room): it
        # hides no bin and leaves the axes the column's width
        handles, labels = ax.get_legend_handles_labels()
        ax_n.legend(
            handles,
            labels,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.32),
            fontsize=8,
            ncol=1,
        )
    fig.suptitle("\n".join(textwrap.wrap(title, int(70 * len(names)))), fontsize=10)
    save(fig, path)


def held_out_of_model(
    ranker: Ranker,
    real: Examples,
    twin_scenes: int,
    twin_seed: int | None,
    cache: str | None,
    render: Callable[..., tuple[np.ndarray, np.ndarray]] = twin_examples,
    scores: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    twin_first: int = 0,
) -> dict[str, dict[str, Any]]:
    """Held-out figures of a model: real frames it never used, twin scenes from a fresh range.

    Args:
        ranker: the model.
        real: labelled real examples; those of frames the model was trained or calibrated
            on (:func:`used_frames`) are left out.
        twin_scenes: twin scenes to render (0: no twin set).
        twin_seed: their seed range (None: the model's recorded held-out range and first
            scene, or the default held-out range).
        cache: twin examples' cache (see :func:`twin_examples`).
        render: ``(n_scenes, seed, cache, first=…) → (X, y)`` (the twin; tests pass a fake).
        scores: filled with each set's ``(y, decision)``, the labels and the ranker's
            decision values (its ROC curve).
        twin_first: the first scene of ``twin_seed``'s range.

    Raises:
        InputError: twin scenes the model was trained or calibrated on.
    """
    from perception.ranker import held_out_figures

    out: dict[str, dict[str, Any]] = {}
    keys, folders = used_frames(ranker)
    fresh = [f for f in real.frames if f not in keys and f.split("/", 1)[0] not in folders]
    Xr, yr = real.of_frames(set(fresh))
    if len(yr):
        if scores is not None:
            scores["real"] = (yr, ranker.decision_function(Xr))
        out["real"] = {
            **held_out_figures(ranker, Xr, yr),
            "data": {"frames": fresh, "left_out": len(real.frames) - len(fresh)},
        }
    if twin_scenes:
        recorded = ranker.meta.get("held_out", {}).get("twin", {}).get("data", {}).get("twin", {})
        seed, first = twin_seed, twin_first
        if seed is None:
            seed, first = twin_block(None, "held_out")
            if "seed" in recorded:
                seed, first = int(recorded["seed"]), int(recorded.get("first", 0))
        lo = seed * TWIN_RANGE_SIZE + first
        used = used_twin_seeds(ranker)
        if any(a < lo + twin_scenes and lo < b for a, b in used):
            raise InputError(
                f"twin scenes {lo}–{lo + twin_scenes - 1} trained or calibrated this model; "
                "pick another range (used: "
                + ", ".join(f"{a}–{b - 1}" for a, b in sorted(used))
                + ")"
            )
        Xt, yt = render(twin_scenes, seed, cache, first=first)
        if scores is not None:
            scores["twin"] = (yt, ranker.decision_function(Xt))
        out["twin"] = {
            **held_out_figures(ranker, Xt, yt),
            "data": {"twin": {"seed": seed, "first": first, "scenes": twin_scenes}},
        }
    return out


def _paper_protocol(args: argparse.Namespace, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """The paper's ROC AUC over random splits of DATA (``{}`` when DATA holds too few)."""
    need = args.train if args.unbalanced else args.train // 2
    if len(y) <= args.train or min(int(y.sum()), int(len(y) - y.sum())) <= need:
        print(
            f"{len(y)} segments ({int(y.sum())} wrong): too few for the paper's protocol "
            f"({args.train} to train and more to test), skipped"
        )
        return {}
    splits = split_aucs(
        X,
        y,
        n_splits=args.splits,
        n_train=args.train,
        balanced=not args.unbalanced,
        tune=args.tune,
    )
    auc = float(np.mean([sp["auc"] for sp in splits]))
    print(
        f"{len(y)} segments ({int(y.sum())} wrong); ROC AUC over {len(splits)} splits of "
        f"{args.train} training examples: {auc:.3f} "
        f"({', '.join(format(sp['auc'], '.3f') for sp in splits)})"
    )
    return {"auc": auc, "splits": splits}


def _twin_to_real(args: argparse.Namespace, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """ROC AUC on DATA of rankers trained on ``--twin N`` twin scenes alone."""
    from sklearn.metrics import roc_auc_score

    from perception.ranker import Ranker
    from perception.ranker_examples import align_moments

    Xt, yt = _twin_role(args, "train", args.twin, "training (--twin)")
    raw = Ranker(tune=args.tune).fit(Xt, yt).decision_function(X)
    p = Ranker(tune=args.tune).fit(align_moments(Xt, X), yt).decision_function(X)
    out = {
        "auc": float(roc_auc_score(y, p)),
        "auc_unaligned": float(roc_auc_score(y, raw)),
        "n_train": len(yt),
        "n_wrong_train": int(yt.sum()),
        "n_test": len(y),
        "scenes": int(args.twin),
    }
    print(
        f"train on {len(yt)} twin segments ({args.twin} scenes), test on {len(y)} real: "
        f"ROC AUC {out['auc']:.3f} (features aligned to the real ones' moments; "
        f"unaligned {out['auc_unaligned']:.3f})"
    )
    return out


def _category_ranker(
    real: Examples,
    train_cats: np.ndarray,
    keep: np.ndarray,
    twin: tuple[np.ndarray, np.ndarray] | None,
    tune: bool,
) -> Ranker:
    """A ranker fitted on the real examples ``keep`` (and the twin's), real and twin weighing
    the same, and calibrated out of fold, each category (the twin one group) left out in
    turn (:meth:`perception.ranker.Ranker.calibrate_out_of_fold`)."""
    from perception.ranker import Ranker
    from perception.ranker_examples import domain_weights

    parts = [(real.X[keep], real.y[keep], "real")] + ([(twin[0], twin[1], "twin")] if twin else [])
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    dom = np.concatenate([np.full(len(p[1]), p[2]) for p in parts])
    groups = np.concatenate([train_cats[keep], np.full(len(y) - int(keep.sum()), "twin")])
    ranker = Ranker(tune=tune).fit(X, y, domain_weights(dom))
    return ranker.calibrate_out_of_fold(groups)


def leave_category_out(
    real: Examples,
    twin: tuple[np.ndarray, np.ndarray] | None,
    tune: bool = True,
    held_out_twin: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict[str, dict[str, Any]]:
    """ROC AUC, ECE and reliability bins per held-out scene category, the ranker trained on
    the others.

    For each category of ``real.frames``: a ranker fitted on every frame of the other
    categories and the twin examples, real and twin weighing the same in total
    (:func:`perception.ranker_examples.domain_weights`), its probabilities calibrated on its own
    out-of-fold decision values with each of those categories (and the twin) left out in turn,
    sigmoid or isotonic by the ECE on the left-out groups
    (:meth:`perception.ranker.Ranker.calibrate_out_of_fold`); it is scored on the held-out
    category. ``"pooled"`` scores every held-out category's probabilities together (each from
    its own ranker): the one set large enough for an ECE near 0.05 to be told from sampling
    noise. With ``held_out_twin`` a ranker fitted the same way on all the real categories
    is scored on those twin scenes (``"twin held-out"``).

    Args:
        real: labelled real examples with their frames.
        twin: twin ``(X, y)`` to train on too, or None.
        tune: choose ``C`` and ``gamma`` by cross-validation on each training set.
        held_out_twin: twin ``(X, y)`` of scenes no ranker trains on, or None.

    Returns:
        ``{set: figures}``, the figures of :func:`perception.ranker.held_out_figures` plus
        ``"n_train"``, ``"n_frames"`` and ``"choice"`` (each candidate map's ECE on the
        groups it was not fitted on); a category whose held-out or training segments are all
        of one class gets ``"auc": None, "ece": None``.
    """
    from perception.calibration import N_BINS
    from perception.categories import scene_category
    from perception.ranker import RankerModelError, held_out_figures, pooled_figures

    cats = np.array([scene_category(f) for f in real.frames])
    ex_cat = cats[real.scene] if len(real.scene) else np.zeros(0, dtype=cats.dtype)
    out: dict[str, dict[str, Any]] = {}
    pooled: list[tuple[np.ndarray, np.ndarray, str]] = []
    for cat in dict.fromkeys(cats.tolist()):
        held = ex_cat == cat
        row: dict[str, Any] = {
            "n": int(held.sum()),
            "n_wrong": int(real.y[held].sum()),
            "n_frames": int(np.count_nonzero(cats == cat)),
            "n_train": int((~held).sum()) + (len(twin[1]) if twin else 0),
        }
        try:
            if len(np.unique(real.y[held])) < 2:
                raise RankerModelError(f"held-out {cat} has one class")
            ranker = _category_ranker(real, ex_cat, ~held, twin, tune)
        except RankerModelError as exc:
            out[cat] = {**row, "auc": None, "ece": None, "why": str(exc)}
            continue
        Xh, yh = real.X[held], real.y[held]
        out[cat] = {**row, **held_out_figures(ranker, Xh, yh), "choice": ranker.calibration_choice}
        pooled.append((yh, ranker.predict_proba(Xh), cat))
    if pooled:
        out["pooled"] = {
            **pooled_figures([(y, p) for y, p, _ in pooled], N_BINS),
            "n_frames": len(real.frames),
            "categories": [c for _, _, c in pooled],
        }
    if held_out_twin is not None and len(held_out_twin[1]):
        try:
            ranker = _category_ranker(real, ex_cat, np.ones(len(real.y), bool), twin, tune)
            out["twin held-out"] = {
                **held_out_figures(ranker, *held_out_twin),
                "n_train": len(real.y) + (len(twin[1]) if twin else 0),
                "choice": ranker.calibration_choice,
            }
        except RankerModelError as exc:
            n = len(held_out_twin[1])
            out["twin held-out"] = {"n": n, "auc": None, "ece": None, "why": str(exc)}
    return out


def category_lines(table: dict[str, dict[str, Any]]) -> list[str]:
    """The leave-category-out table as printed lines: a header, then per held-out set its
    segments, wrong ones, ROC AUC, ECE, the ECE a perfectly calibrated ranker would show on as
    many (the floor) and the calibration map used (``n/a`` where unmeasured)."""
    lines = [
        f"leave-category-out: {'segments':>8s} {'wrong':>6s} {'ROC AUC':>8s} {'ECE':>6s} "
        f"{'floor':>6s}  map (held-out ECE of each candidate)"
    ]
    for cat, r in table.items():
        auc = "n/a" if r.get("auc") is None else format(r["auc"], ".3f")
        ece = "n/a" if r.get("ece") is None else format(r["ece"], ".3f")
        floor = "n/a" if r.get("ece_floor") is None else format(r["ece_floor"], ".3f")
        choice = ", ".join(f"{k} {v:.3f}" for k, v in r.get("choice", {}).items())
        how = r.get("map", "") + (f" ({choice})" if choice else "")
        if cat == "pooled":
            how = f"each category's own ranker, {len(r.get('categories', []))} categories"
        lines.append(
            f"  {cat:16s} {r['n']:8d} {r.get('n_wrong', 0):6d} {auc:>8s} {ece:>6s} {floor:>6s}"
            f"  {how}"
        )
    return lines


def _twin_role(
    args: argparse.Namespace, role: str, n: int, purpose: str
) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` twin scenes of a role (``train``, ``held_out``; :func:`twin_block` of
    ``--twin-range``), through the role's cache."""
    seed, first = twin_block(args.twin_range, role)
    return Settings.of(args).render(n, seed, twin_cache(args.cache, role), purpose, first)


def _by_category(args: argparse.Namespace, real: Examples) -> dict[str, Any]:
    """``--by category``: the leave-category-out figures, printed, and their diagrams."""
    out: dict[str, Any] = {}
    twin = _twin_role(args, "train", args.twin, "training (--twin)") if args.twin else None
    held_twin = (
        _twin_role(
            args,
            "held_out",
            args.held_out_twin,
            "the held-out twin set (--held-out-twin; 0: none)",
        )
        if args.held_out_twin
        else None
    )
    out["by_category"] = leave_category_out(real, twin, args.tune, held_twin)
    for line in category_lines(out["by_category"]):
        print(line)
    if args.plot or args.json:
        by_plot = Path(args.plot or str(Path(args.json).with_suffix(".png"))).with_suffix(
            ".by-category.png"
        )
        sets = {k: v for k, v in out["by_category"].items() if v.get("bins")}
        plot_reliability(sets, by_plot, "leave-category-out: reliability per held-out set")
        out["by_category_plot"] = str(by_plot)
        print(f"reliability per held-out category → {by_plot}")
    return out


def evaluated_sets(
    by_category: dict[str, dict[str, Any]], held: dict[str, dict[str, Any]], model: str
) -> dict[str, dict[str, Any]]:
    """The held-out sets a run measured, named for the diagram: the leave-category-out
    rankers' pooled real categories and twin scenes (``--by category``; each category's own
    diagram is in ``FILE.by-category.png``), then the model's real frames and twin scenes."""
    sets = {
        f"leave-category-out {k}": v
        for k, v in by_category.items()
        if k in ("pooled", "twin held-out") and v.get("bins")
    }
    sets.update({f"{model} {k}": v for k, v in held.items() if v.get("bins")})
    return sets


def run_eval(args: argparse.Namespace) -> int:
    """Handler of ``interseg ranker eval``."""
    from perception.ranker import DEFAULT_MODEL_PATH, MAX_ECE, MIN_HELD_OUT, Ranker

    settings = Settings.of(args)
    model_path = Path(args.model) if args.model else DEFAULT_MODEL_PATH
    ranker = Ranker.load(model_path)  # a model that cannot be read fails before minutes of work
    real = collect_examples(args.data, args.source, args.cache, args.intrinsics, settings)
    result: dict[str, Any] = {
        **_paper_protocol(args, real.X, real.y),
        "n_examples": len(real.y),
        "n_wrong": int(real.y.sum()),
        "source": args.source,
    }
    if args.twin:
        result["twin"] = _twin_to_real(args, real.X, real.y)
    if args.by == "category":
        result.update(_by_category(args, real))
    scores: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    twin_seed, twin_first = args.held_out_twin_seed, 0
    if twin_seed is None and args.twin_range is not None:
        twin_seed, twin_first = twin_block(args.twin_range, "held_out")
    held = held_out_of_model(
        ranker,
        real,
        args.held_out_twin,
        twin_seed,
        # not the leave-category-out held-out set's file: the model's range may be another
        twin_cache(args.cache, "model-held_out"),
        render=lambda n, seed, cache, first=0: settings.render(
            n,
            seed,
            cache,
            f"{model_path.name}'s held-out figures (--held-out-twin; 0: none)",
            first,
        ),
        scores=scores,
        twin_first=twin_first,
    )
    result["held_out"] = held
    result["model"] = {"path": str(model_path), "calibration_shown": ranker.calibration_shown()}
    if "real" not in held:
        print(f"held-out real: none (every frame of DATA trained or calibrated {model_path.name})")
    for name, fig in held.items():
        print(held_out_line(name, fig))
    print(
        f"{model_path.name}: calibration shown by the figures recorded when it was trained "
        f"(held-out ECE <= {MAX_ECE} on >= {MIN_HELD_OUT} cases of real and twin; recorded: "
        f"{recorded_calibration(ranker.meta)}): {result['model']['calibration_shown']}"
        " (this run's figures above are not written into the model; `interseg ranker train"
        " --held-out …` records its own)"
    )
    plot = args.plot or (
        str(Path(args.json).with_suffix(".reliability.png")) if args.json else None
    )
    if plot:
        sets = evaluated_sets(result.get("by_category", {}), held, model_path.name)
        plot_reliability(sets, Path(plot), "reliability of every held-out set of this run")
        result["plot"] = plot
        print(f"reliability diagram ({', '.join(sets) or 'no held-out set'}) → {plot}")
        from behaviours.plotting import plot_roc

        roc = Path(plot).with_suffix(".roc.png")
        plot_roc({f"held-out {k}": v for k, v in scores.items()}, roc, f"{model_path.name}: ROC")
        result["roc_plot"] = str(roc)
        print(f"ROC curves → {roc} (beside --plot)")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0
