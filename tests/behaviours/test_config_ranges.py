"""One mechanism checks every number of the configuration: each has a range (listed, or the
rule for tuning parameters), NaN and infinity are refused, and a refusal names the file and
the dotted field."""

from __future__ import annotations

import dataclasses
import inspect
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from behaviours.config import AppConfig, BudgetConfig, load_config
from behaviours.config_ranges import NOT_SHARES, RANGES, SHARES_BY_DOC, is_share, range_of
from bus.errors import ConfigError


def _numbers(section: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted name, default) of every number (and nullable number) of ``section``."""
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        path = f"{prefix}.{f.name}".strip(".")
        if dataclasses.is_dataclass(value):
            yield from _numbers(value, path)
        elif value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            yield path, value


NUMBERS = list(_numbers(AppConfig()))

#: How a field's docstring says it is a share of a whole.
SHARE_TEXT = re.compile(
    r"this (share|fraction)|\bshare of\b|fraction of|\(0\s*[–…-]\s*1\)|0\s*[–…]\s*1\b"
)


def _field_docs(cls: type[Any]) -> dict[str, str]:
    """Field name → its text in the ``Attributes:`` section of ``cls``'s docstring."""
    doc = inspect.getdoc(cls) or ""
    block = re.search(r"^Attributes:\n(.*?)(?:^\S|\Z)", doc, re.S | re.M)
    out: dict[str, str] = {}
    names: list[str] = []
    for line in block.group(1).splitlines() if block else []:
        entry = re.match(r"^    (\w+(?:, \w+)*): ?(.*)", line)
        if entry:
            names = entry.group(1).split(", ")
            out.update({n: entry.group(2) for n in names})
        elif line.startswith("        "):
            out.update({n: f"{out[n]} {line.strip()}" for n in names})
    return out


def _documented(section: Any, prefix: str = "") -> Iterator[tuple[str, Any, str]]:
    """(dotted name, default, docstring text) of every number of ``section``."""
    docs = _field_docs(type(section))
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        path = f"{prefix}.{f.name}".strip(".")
        if dataclasses.is_dataclass(value):
            yield from _documented(value, path)
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield path, value, docs.get(f.name, "")


def _yaml(path: str, value: str) -> str:
    *sections, name = path.split(".")
    text = f"{name}: {value}"
    for section in reversed(sections):
        text = f"{section}: {{{text}}}"
    return text + "\n"


def test_the_sweep_sees_every_section() -> None:
    names = {p for p, _ in NUMBERS}
    assert {"budget.max_seconds", "manipulation.retry.tries", "tick_period_s"} <= names
    assert any(p.startswith("perception.tracking.tracker.icp.") for p in names)
    assert len(names) > 150


def test_every_number_of_the_application_and_the_push_policy_has_a_listed_range() -> None:
    """The application's own sections, the node sections' own numbers and the push retry and
    tracking top level are listed; only the packages' tuning parameters (tracker, descriptor,
    segmentation, planner, twin) take the general rule."""
    tuning = (
        "perception.tracking.tracker.",
        "perception.tracking.descriptor.",
        "perception.segment.",
        "manipulation.planner.",
        "sim.",
    )
    unlisted = [p for p, _ in NUMBERS if not p.startswith(tuning) and p not in RANGES]
    assert not unlisted
    assert set(RANGES) <= {p for p, _ in NUMBERS}  # no range for a field that is gone


@pytest.mark.parametrize("bad", [".nan", ".inf", "-.inf"])
@pytest.mark.slow
def test_nan_and_infinity_are_refused_everywhere(bad: str, tmp_path: Path) -> None:
    cfg = tmp_path / "c.yaml"
    for path, _ in NUMBERS:
        cfg.write_text(_yaml(path, bad))
        with pytest.raises(ConfigError) as info:
            load_config(cfg)
        message = str(info.value)
        assert message.startswith(f"{cfg}: {path} must be "), message


@pytest.mark.slow
def test_every_default_is_in_its_range_and_each_end_is_enforced(tmp_path: Path) -> None:
    cfg = tmp_path / "c.yaml"
    for path, default in NUMBERS:
        if default is None:
            continue
        rng = range_of(path, default)
        assert rng.allows(default), path
        for outside in (rng.low - 1, rng.high + 1):
            if abs(outside) == float("inf"):
                continue
            cfg.write_text(_yaml(path, repr(outside)))
            with pytest.raises(ConfigError, match="^" + re.escape(f"{cfg}: {path} must be ")):
                load_config(cfg)
        if not rng.low_open and abs(rng.low) != float("inf"):
            cfg.write_text(_yaml(path, repr(rng.low)))
            load_config(cfg)  # the end itself is allowed


def test_code_that_builds_a_section_meets_the_same_ranges() -> None:
    with pytest.raises(ConfigError, match=r"budget\.max_seconds must be seconds in"):
        BudgetConfig(max_seconds=float("inf"))
    with pytest.raises(ConfigError, match=r"budget\.max_seconds"):
        BudgetConfig(max_seconds=0.0)
    assert BudgetConfig(max_pushes=None).max_pushes is None


def test_a_share_is_told_by_a_whole_word_of_its_name() -> None:
    assert is_share("a.b.max_overlap") and is_share("x.tip_height_fraction")
    assert is_share("contest_shared") and is_share("a.min_part_share")
    assert not is_share("a.stop_ratio") and not is_share("a.shares_m")
    assert not is_share("a.sharefraction") and not is_share("overlap.width_m")


def test_shares_of_a_whole_are_0_to_1_and_their_exceptions_are_not(tmp_path: Path) -> None:
    """Every number named as a share is refused above 1 (5.0 was taken before); the listed
    exceptions and ratios that may exceed 1 still take a value above 1."""
    shares = [p for p, _ in NUMBERS if is_share(p) and p not in RANGES]
    expected = {
        "manipulation.planner.tip_height_fraction",
        "manipulation.planner.max_hidden_share",
        "perception.tracking.tracker.max_overlap",
        "perception.tracking.tracker.claim_overlap",
        "perception.tracking.tracker.contest_overlap",
        "perception.tracking.descriptor.merge_min_share",
        "perception.tracking.descriptor.merge_max_share",
    }
    assert expected <= set(shares)
    assert {p for p, _ in NUMBERS} >= NOT_SHARES  # no exception for a field that is gone
    cfg = tmp_path / "c.yaml"
    for path in shares:
        cfg.write_text(_yaml(path, "5.0"))
        with pytest.raises(ConfigError, match="^" + re.escape(f"{cfg}: {path} must be ")):
            load_config(cfg)
    for path in (*NOT_SHARES, "perception.segment.attention.stop_ratio"):
        cfg.write_text(_yaml(path, "5.0"))
        load_config(cfg)


def test_the_field_docs_are_read_as_written() -> None:
    class Example:
        """Doc.

        Attributes:
            a, b: shared text
                continued.
            c: this share of it.
        """

    assert _field_docs(Example) == {
        "a": "shared text continued.",
        "b": "shared text continued.",
        "c": "this share of it.",
    }


def test_a_number_documented_as_a_share_of_a_whole_is_ranged_0_to_1(tmp_path: Path) -> None:
    """What the docstrings call a share, a fraction or a 0–1 multiple has a range within
    0…1 (a negative end only where the docstring gives negative values a meaning), and a
    file with 1.5 is refused naming the file and the field."""
    documented = [(p, d) for p, d, doc in _documented(AppConfig()) if SHARE_TEXT.search(doc)]
    paths = {p for p, _ in documented}
    assert {
        "perception.tracking.tracker.moved_better",
        "perception.tracking.tracker.apart_nearer",
        "perception.tracking.tracker.better_match",
        "perception.tracking.descriptor.colour_mass",
        "perception.tracking.descriptor.merge_max_conflict",
    } <= paths
    assert set(SHARES_BY_DOC) <= {p for p, _ in NUMBERS}  # no entry for a field that is gone
    cfg = tmp_path / "c.yaml"
    for path, default in documented:
        rng = range_of(path, default)
        assert rng.high <= 1.0, f"{path}: {rng.rule()}"
        assert rng.low >= 0.0 or path == "perception.tracking.descriptor.visible_retry_violations"
        cfg.write_text(_yaml(path, "1.5"))
        with pytest.raises(ConfigError, match="^" + re.escape(f"{cfg}: {path} must be ")):
            load_config(cfg)


def test_the_visible_points_retry_can_be_switched_off_as_documented(tmp_path: Path) -> None:
    path = "perception.tracking.descriptor.visible_retry_violations"
    cfg = tmp_path / "c.yaml"
    cfg.write_text(_yaml(path, "-1.0"))
    assert load_config(cfg).perception.tracking.descriptor.visible_retry_violations == -1.0
