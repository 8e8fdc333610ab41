"""The range of every number of the configuration file (:mod:`behaviours.config`), and the
checks the sections and the loader share.

:func:`range_of` gives a number's range by its dotted field name: listed in :data:`RANGES`
(with the shares of a whole that their names do not tell, :data:`SHARES_BY_DOC`), else 0…1
for a share of a whole (a name with ``share``, ``fraction`` or ``overlap``, :func:`is_share`),
else the rule of :func:`default_range` (finite, and not below zero or one where its default is
not). A value out of range is a :class:`bus.errors.ConfigError` naming the dotted field.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any

from bus.errors import ConfigError
from bus.limits import MAX_FORCE_LIMIT_N, MAX_WORLD_COORD_M

__all__ = [
    "MAX_CONFIG_CHARS",
    "MAX_PUSH_DISTANCE_M",
    "MAX_SECONDS",
    "MAX_TICK_PERIOD_S",
    "MAX_WORD_DELAY_S",
    "NOT_SHARES",
    "RANGES",
    "SHARES_BY_DOC",
    "SHARE_WORDS",
    "UNIT",
    "Range",
    "check_numbers",
    "count_range",
    "default_range",
    "is_number",
    "is_numeric",
    "is_point",
    "is_share",
    "is_whole",
    "range_of",
    "require",
    "seconds_range",
]

#: Longest push, metres: more than twice the paper's longest (0.20), well short of a table's
#: width; a longer one only sweeps objects off the table.
MAX_PUSH_DISTANCE_M = 0.5
#: Slowest tick, seconds: the tree looks at the wrench guard once a tick.
MAX_TICK_PERIOD_S = 1.0


@dataclass(frozen=True)
class Range:
    """The values a numeric field may take: finite, in [``low``, ``high``] (``(low, high]``
    with ``low_open``), a whole number with ``whole``; ``unit`` is named in messages."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    whole: bool = False
    unit: str = ""

    def allows(self, value: Any) -> bool:
        """Whether ``value`` is a number (not a bool) in the range."""
        if not (is_whole(value) if self.whole else is_number(value)):
            return False
        above = value > self.low if self.low_open else value >= self.low
        return bool(above and value <= self.high)

    def rule(self) -> str:
        """The range in words, e.g. ``seconds in (0, 3600]``."""
        kind = "a whole number" if self.whole else (self.unit or "a finite number")
        if math.isinf(self.high):
            bound = f"> {self.low:g}" if self.low_open else f"≥ {self.low:g}"
            return kind if math.isinf(self.low) else f"{kind} {bound}"
        return f"{kind} in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"


def seconds_range(high: float) -> Range:
    return Range(0.0, high, low_open=True, unit="seconds")


def count_range(low: int, high: int) -> Range:
    return Range(low, high, whole=True)


UNIT = Range(0.0, 1.0)
#: Slowest typing of the robot's lines, seconds per word.
MAX_WORD_DELAY_S = 1.0
#: Longest config file, characters (the full file with every section is about 10 000).
MAX_CONFIG_CHARS = 1_000_000
#: Longest timeout or budget, seconds (a day).
MAX_SECONDS = 86400.0

#: Shares of a whole (0…1) whose names do not say so (:func:`is_share` reads names): their
#: docstrings do ("this share of", "this fraction of", "a multiple (0–1)").
SHARES_BY_DOC = (
    "perception.segment.mrf.change_tol",
    "perception.tracking.tracker.change.colour_threshold",
    "perception.tracking.tracker.icp.min_visible",
    "perception.tracking.tracker.icp.push_backward",
    "perception.tracking.tracker.verify.max_foreign_unchanged",
    "perception.tracking.tracker.verify.min_foreign_enclosure",
    "perception.tracking.tracker.verify.max_seam_valley",
    "perception.tracking.tracker.verify.max_seam_jump",
    "perception.tracking.tracker.better_match",
    "perception.tracking.tracker.colour_region_min",
    "perception.tracking.tracker.moved_better",
    "perception.tracking.tracker.apart_nearer",
    "perception.tracking.tracker.push_across",
    "perception.tracking.descriptor.min_intersection",
    "perception.tracking.descriptor.min_visible",
    "perception.tracking.descriptor.min_inliers",
    "perception.tracking.descriptor.max_outside",
    "perception.tracking.descriptor.box_learned_extent",
    "perception.tracking.descriptor.box_colour_mass",
    "perception.tracking.descriptor.colour_mass",
    "perception.tracking.descriptor.region_min_similarity",
    "perception.tracking.descriptor.merge_max_conflict",
    "perception.tracking.descriptor.max_colour_violations",
    "perception.tracking.descriptor.max_sunk",
)

#: The range of each number of the configuration, by dotted field name.
RANGES: dict[str, Range] = {
    **{
        f"policy.{n}": UNIT
        for n in ("confident_below", "confident_below_alone", "ask_above", "push_above")
    },
    "budget.max_questions": count_range(0, 1000),
    "budget.max_pushes": count_range(0, 1000),
    "budget.pushes_per_segment": count_range(0, 100),
    "budget.push_cap": count_range(0, 1000),
    "budget.max_seconds": seconds_range(MAX_SECONDS),
    "budget.max_rounds": count_range(1, 100_000),
    **{
        f"timeouts.{n}": seconds_range(3600.0)
        for n in (
            "capture_s",
            "segment_s",
            "rank_s",
            "analyse_s",
            "track_s",
            "push_s",
            "ask_s",
            "answer_s",
            "stop_s",
            "service_wait_s",
        )
    },
    "timeouts.retries": count_range(0, 10),
    "safety.max_force_N": Range(0.0, MAX_FORCE_LIMIT_N, low_open=True, unit="newtons"),
    "safety.wrench_max_age_s": seconds_range(10.0),
    "workspace.push_distance_m": Range(0.0, MAX_PUSH_DISTANCE_M, low_open=True, unit="metres"),
    "perception.tracking.pixel_stride": count_range(1, 8),
    "perception.tracking.learn_pushes": count_range(1, 100),
    "manipulation.retry.tries": count_range(1, 10),
    "manipulation.retry.repeat_tip_height_fraction": UNIT,
    "manipulation.retry.repeat_tip_engagement_m": Range(0.0, 0.2, unit="metres"),
    "manipulation.tool_offset_m": Range(0.0, 0.5, unit="metres"),
    "manipulation.move_timeout_s": seconds_range(3600.0),
    "manipulation.state_timeout_s": seconds_range(3600.0),
    "dialog.word_delay_s": Range(0.0, MAX_WORD_DELAY_S, unit="seconds"),
    # the planner's and the twin's own checks, in the same words
    **{
        f"manipulation.planner.{n}": Range(0.10, 0.20, unit="metres")
        for n in ("push_distance_m", "short_push_m")
    },
    **{
        f"manipulation.planner.{n}_force_limit_N": Range(
            0.0, MAX_FORCE_LIMIT_N, low_open=True, unit="newtons"
        )
        for n in ("approach", "lower", "push")
    },
    "sim.physics_hz": Range(0.0, 10_000.0, low_open=True, unit="hertz"),
    "sim.default_density_kg_m3": Range(0.0, 50_000.0, low_open=True, unit="kg/m³"),
    "sim.stereo_baseline_m": Range(0.0, 1.0, low_open=True, unit="metres"),
    "sim.near_m": Range(0.0, 10.0, low_open=True, unit="metres"),
    "sim.far_m": Range(0.0, 100.0, low_open=True, unit="metres"),
    "sim.max_speed_mps": Range(0.0, 5.0, low_open=True, unit="metres per second"),
    "sim.acceleration_mps2": Range(0.0, 50.0, low_open=True, unit="metres per second²"),
    "sim.pad_stiffness_N_per_m": Range(0.0, 1e6, low_open=True, unit="newtons per metre"),
    "tick_period_s": seconds_range(MAX_TICK_PERIOD_S),
    "snapshot_every": count_range(1, 10_000),
    "segmented_f": UNIT,
    **{p: UNIT for p in SHARES_BY_DOC},
    # a share of the visible points, or negative: no visible-points retry
    "perception.tracking.descriptor.visible_retry_violations": Range(-1.0, 1.0),
}


def default_range(default: float) -> Range:
    """The range of a number :data:`RANGES` does not list (a tuning parameter): finite, of
    its default's kind (whole or not), ≥ 1 where its default is a count ≥ 1, else ≥ 0 where
    its default is (a size, a share, a count)."""
    if default is None:  # a number that may be left out: finite, any sign
        return Range(-math.inf)
    whole = is_whole(default)
    if whole and default >= 1:
        return Range(1, whole=True)
    return Range(0.0 if default >= 0 else -math.inf, whole=whole)


#: Words that, in a number's name, make it a share of a whole: 0…1 (:func:`range_of`).
SHARE_WORDS = frozenset({"share", "shared", "fraction", "overlap"})
#: Numbers named with a share word that are not shares of a whole, by dotted field name.
NOT_SHARES = frozenset(
    {
        # a multiple of the learned points' pixel count ("at most this multiple of it")
        "perception.tracking.descriptor.region_max_share",
    }
)


def is_share(path: str) -> bool:
    """Whether the number at dotted ``path`` is a share of a whole by its name: one of the
    words of its last part is in :data:`SHARE_WORDS`, and it is not in :data:`NOT_SHARES`."""
    words = path.rsplit(".", 1)[-1].split("_")
    return path not in NOT_SHARES and not SHARE_WORDS.isdisjoint(words)


def range_of(path: str, default: Any) -> Range:
    """The range of the number at dotted ``path`` whose default is ``default``: listed in
    :data:`RANGES`, else 0…1 for a share (:func:`is_share`), else :func:`default_range`."""
    if path in RANGES:
        return RANGES[path]
    return UNIT if is_share(path) else default_range(default)


def check_numbers(section: Any, prefix: str) -> None:
    """Raise a ConfigError naming the first number of ``section`` (at dotted ``prefix``) out
    of its range (a field whose default is ``None`` may be ``None``)."""
    for f in dataclasses.fields(section):
        if f.default is dataclasses.MISSING:
            continue  # a section (default_factory), checked when made
        value, default = getattr(section, f.name), f.default
        path = f"{prefix}.{f.name}".strip(".")
        if default is None and value is None:
            continue
        if default is None or is_numeric(default):
            rng = range_of(path, default)
            require(rng.allows(value), path, rng.rule(), value)


def is_numeric(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """A finite real number (not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def is_whole(value: Any) -> bool:
    """A whole number (not a bool)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_point(value: Any) -> bool:
    """Three finite coordinates within :data:`~bus.limits.MAX_WORLD_COORD_M`, metres."""
    try:
        coords = list(value)
    except TypeError:
        return False
    return (
        not isinstance(value, str)
        and len(coords) == 3
        and all(is_number(c) and abs(c) <= MAX_WORLD_COORD_M for c in coords)
    )


def require(ok: bool, where: str, rule: str, value: Any) -> None:
    """Raise a ConfigError naming the field ``where`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{where} must be {rule}, got {value!r}")
