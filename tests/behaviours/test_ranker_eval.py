"""Leave-category-out ranking figures (``interseg ranker eval --by category``)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from behaviours.commands.ranker import Examples
from behaviours.commands.ranker.evaluate import category_lines, leave_category_out
from perception.features import FEATURE_NAMES


def _examples(per_frame: int = 12, flip: str | None = None) -> Examples:
    """Frames of three mOSD categories; wrong segments have larger first features.

    ``flip``: the category whose labels are inverted (what a ranker trained on the others
    cannot rank).
    """
    rng = np.random.default_rng(0)
    frames = [f"mosd-learn/learn{k}.pcd" for k in (*range(0, 8), *range(17, 25))] + [
        f"mosd-complex/complex{k}.pcd" for k in range(55, 63)
    ]
    X, y, scene = [], [], []
    for i, f in enumerate(frames):
        lab = np.arange(per_frame) % 2
        x = rng.normal(0.0, 1.0, (per_frame, len(FEATURE_NAMES)))
        x[:, :3] += 2.0 * lab[:, None]
        if flip and f.startswith(flip):
            lab = 1 - lab
        X.append(x)
        y.append(lab)
        scene.append(np.full(per_frame, i))
    return Examples(np.concatenate(X), np.concatenate(y), np.concatenate(scene), frames)


@pytest.mark.slow
def test_each_category_is_scored_by_a_ranker_that_never_saw_it() -> None:
    ex = _examples()
    table = leave_category_out(ex, None, tune=False)
    assert list(table) == ["boxes", "stacked", "cluttered", "pooled"]
    for cat in ("boxes", "stacked", "cluttered"):
        row = table[cat]
        assert row["n"] == 8 * 12
        assert row["n_train"] == 16 * 12  # the held-out category's frames are not in it
        assert row["auc"] > 0.9
        assert 0.0 <= row["ece"] <= 1.0
        assert row["map"].startswith("out-of-fold ")
        assert set(row["choice"]) == {"sigmoid", "isotonic"}
        assert sum(b["n"] for b in row["bins"]) == row["n"]
    assert table["pooled"]["n"] == 3 * 8 * 12 and table["pooled"]["ece_floor"] > 0
    lines = category_lines(table)
    assert any(line.strip().startswith("cluttered") for line in lines)
    assert any(line.strip().startswith("pooled") for line in lines)


@pytest.mark.slow
def test_held_out_twin_scenes_get_their_own_row() -> None:
    rng = np.random.default_rng(2)
    lab = np.arange(80) % 2
    X = rng.normal(0.0, 1.0, (80, len(FEATURE_NAMES)))
    X[:, :3] += 2.0 * lab[:, None]
    table = leave_category_out(_examples(), None, tune=False, held_out_twin=(X, lab))
    row = table["twin held-out"]
    assert row["n"] == 80 and row["auc"] > 0.9 and row["n_train"] == 24 * 12


@pytest.mark.slow
def test_a_category_unlike_the_others_shows_in_its_own_row() -> None:
    table = leave_category_out(_examples(flip="mosd-complex"), None, tune=False)
    assert table["cluttered"]["auc"] < 0.2
    twin = (np.random.default_rng(1).normal(0, 1, (40, len(FEATURE_NAMES))), np.arange(40) % 2)
    with_twin = leave_category_out(_examples(), twin, tune=False)
    assert (
        with_twin["boxes"]["n_train"]
        > leave_category_out(_examples(), None, tune=False)["boxes"]["n_train"]
    )


def test_twin_scenes_say_what_they_are_for_and_are_rendered_once(
    monkeypatch: pytest.MonkeyPatch, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:  # type: ignore[no-untyped-def]
    """``ranker eval`` renders its held-out twin scenes once: it says so first, and keeps
    them in the user's cache; a changed twin or perception renders them again."""
    import behaviours.commands.ranker as rk

    rendered: list[tuple[int, int]] = []

    def render(n: int, seed: int, *settings: object) -> tuple[np.ndarray, np.ndarray]:
        rendered.append((n, seed))
        return np.ones((n, len(FEATURE_NAMES))), np.arange(n) % 2

    monkeypatch.setattr(rk, "render_twin_examples", render)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    cache = rk.twin_cache(None, "held_out")
    assert cache == str(tmp_path / "interseg" / "twin-held_out.npz")
    X, y = rk.twin_examples(4, 2, cache, "the held-out figures")
    err = capsys.readouterr().err
    said = f"rendering 4 twin scenes (seed range 2) for the held-out figures; kept in {cache}"
    assert said in err
    X2, y2 = rk.twin_examples(4, 2, cache, "the held-out figures")
    assert rendered == [(4, 2)] and "from cache" in capsys.readouterr().err
    np.testing.assert_array_equal(X, X2)
    np.testing.assert_array_equal(y, y2)
    rk.twin_examples(5, 2, cache)  # another number of scenes: not the cached ones
    monkeypatch.setattr(rk, "code_digest", lambda: "changed")
    rk.twin_examples(5, 2, cache)
    assert rendered == [(4, 2), (5, 2), (5, 2)]
    (tmp_path / "interseg" / "twin-held_out.npz").write_bytes(b"not a cache")
    rk.twin_examples(5, 2, cache)
    assert "not a cache of twin examples" in capsys.readouterr().err and len(rendered) == 4
    rk.twin_examples(5, 2, cache, first=666)  # a later block of the range: other scenes
    assert "(seed range 2, from its scene 666)" in capsys.readouterr().err
    assert len(rendered) == 5
    with pytest.raises(rk.InputError, match=r"0\.\.334 from scene 666"):
        rk.twin_examples(335, 2, cache, first=666)


def test_twin_roles_take_disjoint_blocks_of_one_range() -> None:
    from behaviours.commands.ranker import TWIN_RANGE_SIZE, TWIN_SEED_RANGE, twin_block

    assert {r: twin_block(None, r) for r in TWIN_SEED_RANGE} == {
        r: (s, 0) for r, s in TWIN_SEED_RANGE.items()
    }
    firsts = sorted(twin_block(34, r)[1] for r in TWIN_SEED_RANGE)
    assert {twin_block(34, r)[0] for r in TWIN_SEED_RANGE} == {34}
    assert firsts[0] == 0 and all(b - a >= 300 for a, b in itertools.pairwise(firsts))
    assert TWIN_RANGE_SIZE - firsts[-1] >= 300


def test_train_out_of_fold_fits_on_both_roles_and_leaves_categories_out(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    """``ranker train --calibration out-of-fold``: the SVM trains on the training and the
    calibration frames and twin scenes, its map is fitted out of fold over the categories
    and the twin, and the metadata says so; the held-out frames stay out."""
    import behaviours.commands.ranker as rk
    from behaviours.cli import build_parser
    from perception.ranker import Ranker

    ex = _examples()
    monkeypatch.setattr(rk, "collect_examples", lambda *a, **k: ex)

    def render(n: int, seed: int, cache: object, purpose: str, first: int = 0):  # type: ignore[no-untyped-def]
        rng = np.random.default_rng(seed * 1000 + first)
        lab = np.arange(n * 4) % 2
        x = rng.normal(0.0, 1.0, (n * 4, len(FEATURE_NAMES)))
        x[:, :3] += 2.0 * lab[:, None]
        return x, lab

    monkeypatch.setattr(rk.Settings, "render", lambda self, *a, **k: render(*a, **k))
    out = tmp_path / "m.json"
    argv = ["ranker", "train", "d", "--out", str(out), "--no-tune", "--twin-range", "34"]
    argv += ["--twin", "5", "--twin-calibration", "5", "--twin-held-out", "30"]
    args = build_parser("ranker").parse_args([*argv, "--calibration", "out-of-fold"])
    assert args.func(args) == 0
    m = Ranker.load(out)
    assert m.calibration_fit == "out-of-fold" and set(m.calibration_choice) == {
        "sigmoid",
        "isotonic",
    }
    frames = rk.frame_roles(ex.frames)
    fitted = [i for i, f in enumerate(ex.frames) if frames[f] != "held_out"]
    assert len(m.to_json()["y"]) == int(np.isin(ex.scene, fitted).sum()) + 2 * 5 * 4
    assert m.meta["calibration_fit"] == "out-of-fold"
    assert m.meta["held_out"]["twin"]["data"]["twin"] == {"seed": 34, "first": 666, "scenes": 30}
    assert m.meta["calibration"]["twin"] == {"seed": 34, "first": 333, "scenes": 5}
    held = set(m.meta["held_out"]["real"]["data"]["frames"])
    assert held == {f for f, r in frames.items() if r == "held_out"}


def test_the_diagram_shows_every_set_the_run_evaluated() -> None:
    """``ranker eval --plot``: the leave-category-out rankers' pooled and twin sets (when
    measured) and the model's held-out sets, each named for what it is."""
    from behaviours.commands.ranker.evaluate import evaluated_sets

    fig = {"bins": [{"n": 1}]}
    by_cat = {"boxes": fig, "pooled": fig, "twin held-out": fig, "stacked": {"auc": None}}
    sets = evaluated_sets(by_cat, {"real": fig, "twin": fig}, "m.json")
    assert list(sets) == [
        "leave-category-out pooled",
        "leave-category-out twin held-out",
        "m.json real",
        "m.json twin",
    ]
    assert list(evaluated_sets({}, {"twin": fig}, "m.json")) == ["m.json twin"]


def test_recorded_calibration_says_each_sets_figure_or_none() -> None:
    from behaviours.commands.ranker.evaluate import recorded_calibration

    meta = {"held_out": {"twin": {"ece": 0.036, "n": 439}, "real": {"ece": 0.0634, "n": 143}}}
    assert recorded_calibration(meta) == "real ECE 0.063 on 143, twin ECE 0.036 on 439"
    assert recorded_calibration({}) == "none"
    assert recorded_calibration({"held_out": {"real": {"ece": "x"}}}) == "real unreadable"


def test_a_model_that_cannot_be_read_fails_before_the_examples(
    tmp_path, monkeypatch, capsys
) -> None:  # type: ignore[no-untyped-def]
    import behaviours.commands.ranker.evaluate as ev
    from behaviours.cli import main

    def never(*a: object, **k: object) -> None:
        raise AssertionError("examples collected before the model was read")

    monkeypatch.setattr(ev, "collect_examples", never)
    bad = tmp_path / "model.json"
    bad.write_text("not json")
    (tmp_path / "data").mkdir()
    code = main(["ranker", "eval", str(tmp_path / "data"), "--model", str(bad)])
    assert code != 0 and "model.json" in capsys.readouterr().err
