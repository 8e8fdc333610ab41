"""Leave-category-out ranking figures (``interseg ranker eval --by category``)."""

from __future__ import annotations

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
