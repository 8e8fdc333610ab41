"""One mechanism checks every number of the configuration: each has a range (listed, or the
rule for tuning parameters), NaN and infinity are refused, and a refusal names the file and
the dotted field."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from behaviours.config import (
    NOT_SHARES,
    RANGES,
    AppConfig,
    BudgetConfig,
    is_share,
    load_config,
    range_of,
)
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
def test_nan_and_infinity_are_refused_everywhere(bad: str, tmp_path: Path) -> None:
    cfg = tmp_path / "c.yaml"
    for path, _ in NUMBERS:
        cfg.write_text(_yaml(path, bad))
        with pytest.raises(ConfigError) as info:
            load_config(cfg)
        message = str(info.value)
        assert message.startswith(f"{cfg}: {path} must be "), message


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
