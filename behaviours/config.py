"""Configuration of the application and of every node: budgets, the ask-or-push policy,
timeouts, safety, and one section per package whose node has tunables (``perception``,
``manipulation``, ``dialog``, ``sim``).

Frozen dataclasses; :func:`load_config` reads a YAML file (keys as the field names, nested
sections as nested mappings; ``docs/config.md`` shows the format) and the CLI overrides single
fields with :func:`dataclasses.replace`. Every number has a range: :data:`RANGES` by dotted
field name, else 0…1 for a share of a whole (a name with ``share``, ``fraction`` or
``overlap``, :func:`is_share`), else the rule of :func:`default_range` (finite, and not below
zero or one where its default is not). The sections check their fields against it when they
are made; the loader checks every field of every section, and its errors name the file and
the dotted field. The same file configures ``interseg explore``, every ``interseg serve``
node and the eval commands.

Over 500 lines because the whole file format is read and checked in this one module: the
application's sections, the node sections that gather each package's own classes, the ranges
and the loader.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from behaviours.lazy_fields import BuiltWhenRead, section_summary
from bus.errors import ConfigError, IntersegError
from bus.keys import Node, key
from bus.limits import MAX_FORCE_LIMIT_N, MAX_WORLD_COORD_M

if TYPE_CHECKING:
    import numpy as np

    from manipulation.push_ask import RetryConfig
    from manipulation.push_types import PushConfig
    from manipulation.service import ManipulationServiceConfig
    from perception.push.session import PushTrackingConfig
    from perception.segment import SegmentConfig
    from sim.twin_config import TwinConfig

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
        if not (_whole(value) if self.whole else _number(value)):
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


def _seconds(high: float) -> Range:
    return Range(0.0, high, low_open=True, unit="seconds")


def _count(low: int, high: int) -> Range:
    return Range(low, high, whole=True)


_UNIT = Range(0.0, 1.0)
#: Slowest typing of the robot's lines, seconds per word.
MAX_WORD_DELAY_S = 1.0
#: Longest config file, characters (the full file with every section is about 10 000).
MAX_CONFIG_CHARS = 1_000_000
#: Longest timeout or budget, seconds (a day).
MAX_SECONDS = 86400.0

#: The range of each number of the configuration, by dotted field name.
RANGES: dict[str, Range] = {
    **{
        f"policy.{n}": _UNIT
        for n in ("confident_below", "confident_below_alone", "ask_above", "push_above")
    },
    "budget.max_questions": _count(0, 1000),
    "budget.max_pushes": _count(0, 1000),
    "budget.pushes_per_segment": _count(0, 100),
    "budget.push_cap": _count(0, 1000),
    "budget.max_seconds": _seconds(MAX_SECONDS),
    "budget.max_rounds": _count(1, 100_000),
    **{
        f"timeouts.{n}": _seconds(3600.0)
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
    "timeouts.retries": _count(0, 10),
    "safety.max_force_N": Range(0.0, MAX_FORCE_LIMIT_N, low_open=True, unit="newtons"),
    "safety.wrench_max_age_s": _seconds(10.0),
    "workspace.push_distance_m": Range(0.0, MAX_PUSH_DISTANCE_M, low_open=True, unit="metres"),
    "perception.tracking.pixel_stride": _count(1, 8),
    "perception.tracking.learn_pushes": _count(1, 100),
    "manipulation.retry.tries": _count(1, 10),
    "manipulation.retry.repeat_tip_height_fraction": _UNIT,
    "manipulation.retry.repeat_tip_engagement_m": Range(0.0, 0.2, unit="metres"),
    "manipulation.tool_offset_m": Range(0.0, 0.5, unit="metres"),
    "manipulation.move_timeout_s": _seconds(3600.0),
    "manipulation.state_timeout_s": _seconds(3600.0),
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
    "tick_period_s": _seconds(MAX_TICK_PERIOD_S),
    "snapshot_every": _count(1, 10_000),
    "segmented_f": _UNIT,
}


def default_range(default: float) -> Range:
    """The range of a number :data:`RANGES` does not list (a tuning parameter): finite, of
    its default's kind (whole or not), ≥ 1 where its default is a count ≥ 1, else ≥ 0 where
    its default is (a size, a share, a count)."""
    if default is None:  # a number that may be left out: finite, any sign
        return Range(-math.inf)
    whole = _whole(default)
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
    return _UNIT if is_share(path) else default_range(default)


def _check_numbers(section: Any, prefix: str) -> None:
    """Raise a ConfigError naming the first number of ``section`` (at dotted ``prefix``) out
    of its range (a field whose default is ``None`` may be ``None``)."""
    for f in dataclasses.fields(section):
        if f.default is dataclasses.MISSING:
            continue  # a section (default_factory), checked when made
        value, default = getattr(section, f.name), f.default
        path = f"{prefix}.{f.name}".strip(".")
        if default is None and value is None:
            continue
        if default is None or _numeric(default):
            rng = range_of(path, default)
            _require(rng.allows(value), path, rng.rule(), value)


def _numeric(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    """A finite real number (not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _whole(value: Any) -> bool:
    """A whole number (not a bool)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _point(value: Any) -> bool:
    """Three finite coordinates within :data:`~bus.limits.MAX_WORLD_COORD_M`, metres."""
    try:
        coords = list(value)
    except TypeError:
        return False
    return (
        not isinstance(value, str)
        and len(coords) == 3
        and all(_number(c) and abs(c) <= MAX_WORLD_COORD_M for c in coords)
    )


def _require(ok: bool, where: str, rule: str, value: Any) -> None:
    """Raise a ConfigError naming the field ``where`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{where} must be {rule}, got {value!r}")


@dataclass(frozen=True)
class PolicyConfig:
    """When to ask the person and when to push.

    Attributes:
        confident_below: with a person in the loop, a segment whose probability of being
            wrong (the ranker's uncertainty) is below this is confident; when every segment
            is, the run is done.
        confident_below_alone: the same when running autonomously (lower it to verify
            more segments by pushing; on the twin's scenes 0.3 pushed more without
            segmenting more objects).
        ask_above: ask the person about the most uncertain segment only when its
            uncertainty is at least this (a person is in the loop).
        push_above: push the most uncertain segment only when its uncertainty is at least
            this (a segment confirmed by a push is never pushed again).
        ask_when_person: whether to ask at all when a person is in the loop.
        ranker_alone: with nobody in the loop, when the ranker's word alone makes a segment
            confident: ``"calibrated"`` only with a ranker whose calibration was shown on
            held-out twin and real scenes (the rank reply says so), ``"never"`` (only a push
            that verified it), ``"always"``. Otherwise every segment needs a push's evidence.
    """

    confident_below: float = 0.5
    confident_below_alone: float = 0.5
    ask_above: float = 0.5
    push_above: float = 0.5
    ask_when_person: bool = True
    ranker_alone: str = "calibrated"

    def __post_init__(self) -> None:
        _check_numbers(self, "policy")
        _require(
            isinstance(self.ask_when_person, bool),
            "policy.ask_when_person",
            "true or false",
            self.ask_when_person,
        )
        if self.ranker_alone not in ("calibrated", "never", "always"):
            raise ConfigError(
                f"policy.ranker_alone must be calibrated, never or always, "
                f"got {self.ranker_alone!r}"
            )

    def ranker_trusted(self, person: bool, calibration_shown: bool) -> bool:
        """Whether the ranker alone may call a segment confident."""
        if person or self.ranker_alone == "always":
            return True
        return self.ranker_alone == "calibrated" and calibration_shown

    def trust_below(self, person: bool) -> float:
        """The ranker probability under which a segment is confident."""
        return self.confident_below if person else self.confident_below_alone


@dataclass(frozen=True)
class BudgetConfig:
    """What one run may spend.

    Attributes:
        max_questions: questions to the person.
        max_pushes: pushes; ``None`` = ``pushes_per_segment`` for every segment the run has
            seen at once (the most segments of any segmentation), at most ``push_cap``.
        pushes_per_segment: pushes each segment may need (two verify an object and extend
            it; the push paper's 2–3).
        push_cap: the most pushes of a run whose budget follows the scene.
        max_seconds: wall time of the exploration (the report is written after it), seconds;
            a backstop (the push budget ends a run first): 600 s holds the largest push
            budget (24) at the ~20 s a push takes on a loaded two-core machine.
        max_rounds: rounds of ask-or-push (a backstop for rounds that change nothing).
    """

    max_questions: int = 6
    max_pushes: int | None = None
    pushes_per_segment: int = 2
    push_cap: int = 24
    max_seconds: float = 600.0
    max_rounds: int = 60

    def __post_init__(self) -> None:
        _check_numbers(self, "budget")

    def pushes_allowed(self, segments: int) -> int:
        """The push budget of a run that has seen at most ``segments`` segments at once."""
        if self.max_pushes is not None:
            return self.max_pushes
        return min(self.push_cap, self.pushes_per_segment * max(1, segments))

    def may_push(self) -> bool:
        """Whether the run may push at all."""
        return self.max_pushes is None or self.max_pushes > 0


@dataclass(frozen=True)
class TimeoutConfig:
    """How long each service may take, seconds.

    Attributes:
        capture_s: ``head/capture``.
        segment_s: ``perception/segment`` (and ``resegment``).
        rank_s: ``perception/rank``.
        analyse_s: ``perception/analyse``.
        track_s: the push tracker (before / after).
        push_s: ``manipulation/push`` (a whole push: approach, push, retreat).
        ask_s: ``dialog/ask`` (the person's time to answer included).
        answer_s: silence after which the dialog answers ``NoAnswer``.
        stop_s: ``arm/stop``.
        service_wait_s: how long a leaf waits for a service that left the bus to come back.
        retries: how many times a failed call is tried again (after its service is back).
    """

    capture_s: float = 10.0
    segment_s: float = 60.0
    rank_s: float = 20.0
    analyse_s: float = 20.0
    track_s: float = 60.0
    push_s: float = 90.0
    ask_s: float = 75.0
    answer_s: float = 60.0
    stop_s: float = 3.0
    service_wait_s: float = 60.0
    retries: int = 2

    def __post_init__(self) -> None:
        _check_numbers(self, "timeouts")


@dataclass(frozen=True)
class SafetyConfig:
    """The guard that stops the arm.

    Attributes:
        max_force_N: a wrench above this (|force|, newtons) stops the arm and the run; it lies
            above the guarded moves' own force limit, so only an unexpected contact trips it.
        wrench_max_age_s: a wrench older than this is not trusted (no reading: no trip).
    """

    max_force_N: float = 40.0
    wrench_max_age_s: float = 1.0

    def __post_init__(self) -> None:
        _check_numbers(self, "safety")  # max_force_N: at most the bus's largest move limit


@dataclass(frozen=True)
class WorkspaceConfig:
    """The table workspace the arm may push in, world frame, metres (``interseg explore`` and
    ``interseg eval push`` put its floor on the twin's table top).

    Attributes:
        min_world: lower corner (its z is the table surface).
        max_world: upper corner (its z is the highest allowed hand position).
        push_distance_m: how far a push moves an object (0.10–0.20, the paper's range); 0.15
            moves an object clearly more than the tracker's 3 cm and keeps it on the table.
        push_into_free_space: aim each push where no other segment is in the way first
            (then the central points of ``manipulation.retry``).
    """

    min_world: tuple[float, float, float] = (0.25, -0.5, 0.62)
    max_world: tuple[float, float, float] = (0.95, 0.5, 1.10)
    push_distance_m: float = 0.15
    push_into_free_space: bool = True

    def __post_init__(self) -> None:
        for name in ("min_world", "max_world"):
            corner = getattr(self, name)
            _require(
                _point(corner),
                f"workspace.{name}",
                f"[x, y, z], metres, each within {MAX_WORLD_COORD_M:g} of the origin",
                corner,
            )
        _require(
            all(lo < hi for lo, hi in zip(self.min_world, self.max_world, strict=True)),
            "workspace.max_world",
            "above workspace.min_world on every axis",
            self.max_world,
        )
        _check_numbers(self, "workspace")
        _require(
            isinstance(self.push_into_free_space, bool),
            "workspace.push_into_free_space",
            "true or false",
            self.push_into_free_space,
        )

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) float64 lower and upper corners."""
        import numpy as np

        return np.asarray(self.min_world, np.float64), np.asarray(self.max_world, np.float64)

    def on_table(self, table_top_z_m: float, height_m: float = 0.48) -> WorkspaceConfig:
        """The workspace with its floor on a table top at ``table_top_z_m`` and its ceiling
        ``height_m`` above it (0.48: as high as the arm lifts the hand over objects)."""
        return dataclasses.replace(
            self,
            min_world=(self.min_world[0], self.min_world[1], table_top_z_m),
            max_world=(self.max_world[0], self.max_world[1], table_top_z_m + height_m),
        )


def _tracking() -> PushTrackingConfig:
    from perception.push.session import PushTrackingConfig

    return PushTrackingConfig()


def _segment() -> SegmentConfig:
    from perception.segment import SegmentConfig

    return SegmentConfig()


def _retry() -> RetryConfig:
    from manipulation.push_ask import RetryConfig

    return RetryConfig()


def _planner() -> PushConfig:
    from manipulation.push_types import PushConfig

    return PushConfig()


def _twin() -> TwinConfig:
    from sim.twin_config import TwinConfig

    return TwinConfig()


@dataclass(frozen=True)
class PerceptionSection:
    """The perception node's tunables (``interseg serve perception`` and the node ``interseg
    explore`` starts; its classes are imported when a configuration is first built).

    Attributes:
        segment: how a frame is segmented (``perception/segment``,
            :class:`perception.segment.SegmentConfig`).
        tracking: how pushed objects are tracked, verified and learned
            (``perception/push_track``, :class:`perception.push.session.PushTrackingConfig`;
            ``interseg eval push`` uses it too).
    """

    segment: BuiltWhenRead[SegmentConfig] = BuiltWhenRead(_segment)
    tracking: BuiltWhenRead[PushTrackingConfig] = BuiltWhenRead(_tracking)

    def summary(self) -> dict[str, Any]:
        """The sections given or built so far (the others: ``"defaults"``), without building
        any (what a recorded run shows; building imports the perception code)."""
        return section_summary(self)


@dataclass(frozen=True)
class ManipulationSection:
    """The manipulation node's tunables (``interseg serve manipulation``; ``interseg eval
    push`` uses the planner and the retry policy too).

    Attributes:
        planner: the push planner (:class:`manipulation.push_types.PushConfig`); a request's
            push distance (``workspace.push_distance_m``) overrides its ``push_distance_m``.
        retry: how a refused or contact-stopped push is tried again
            (:class:`manipulation.retry.RetryConfig`).
        tool_offset_m: the tool centre point beyond the flange, metres (the twin's and the
            Panda's pusher: 0.105).
        move_timeout_s: the longest one stage of a push may take, seconds.
        state_timeout_s: the longest ``arm/state`` may take, seconds.
    """

    planner: BuiltWhenRead[PushConfig] = BuiltWhenRead(_planner)
    retry: BuiltWhenRead[RetryConfig] = BuiltWhenRead(_retry)
    tool_offset_m: float = 0.105
    move_timeout_s: float = 30.0
    state_timeout_s: float = 3.0

    def __post_init__(self) -> None:
        off = self.tool_offset_m
        _require(
            _number(off) and 0 <= off <= 0.5,
            "manipulation.tool_offset_m",
            "metres in [0, 0.5]",
            off,
        )
        for name in ("move_timeout_s", "state_timeout_s"):
            v = getattr(self, name)
            _require(_number(v) and v > 0, f"manipulation.{name}", "seconds > 0", v)

    def summary(self) -> dict[str, Any]:
        """The values given or built so far (unbuilt defaults: ``"defaults"``), without
        building any (what a recorded run shows)."""
        return section_summary(self)

    def service_config(self, wrench_max_age_s: float = 1.0) -> ManipulationServiceConfig:
        """The manipulation service's configuration of this section (arms and base poses
        from the driver node)."""
        from manipulation.service import ManipulationServiceConfig

        return ManipulationServiceConfig(
            tool_offset_m=self.tool_offset_m,
            push=self.planner,
            move_timeout_s=self.move_timeout_s,
            state_timeout_s=self.state_timeout_s,
            wrench_max_age_s=wrench_max_age_s,
            retry=self.retry,
        )


@dataclass(frozen=True)
class DialogSection:
    """The dialog node's settings (``interseg serve dialog``, and the one ``interseg session``
    starts).

    Attributes:
        voice: speak and listen (espeak-ng and pocketsphinx) instead of typing.
        word_delay_s: on a terminal the robot's lines appear word by word, this many seconds
            apart (0.04: about reading speed); scripted input gets them at once.
    """

    voice: bool = False
    word_delay_s: float = 0.04

    def __post_init__(self) -> None:
        _require(isinstance(self.voice, bool), "dialog.voice", "true or false", self.voice)
        d = self.word_delay_s
        _require(
            _number(d) and 0 <= d <= MAX_WORD_DELAY_S,
            "dialog.word_delay_s",
            f"seconds in [0, {MAX_WORD_DELAY_S:g}]",
            d,
        )


@dataclass(frozen=True)
class AppConfig:
    """Everything the tree needs to know (the wiring adds the bus and the devices).

    Attributes:
        policy: ask-or-push thresholds.
        budget: questions, pushes, time.
        timeouts: per-service timeouts.
        safety: the arm guard.
        workspace: the push workspace and distance.
        perception: the perception node (segmentation, push tracking).
        manipulation: the manipulation node (planner, retries).
        dialog: the dialog node.
        sim: the twin (:class:`sim.twin_config.TwinConfig`): ``interseg serve sim``, the twin
            ``interseg explore`` starts and the eval commands' twins.
        person: whether a person is in the loop (session) or not (exploration).
        robot: the ``<robot>`` key segment.
        tick_period_s: time between ticks, seconds.
        snapshot_every: publish a tree snapshot every n-th tick (changes are always sent).
        segmented_f: an object counts as segmented when its final segment has overlap F at
            least this.
    """

    policy: PolicyConfig = field(default_factory=PolicyConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    timeouts: TimeoutConfig = field(default_factory=TimeoutConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    perception: PerceptionSection = field(default_factory=PerceptionSection)
    manipulation: ManipulationSection = field(default_factory=ManipulationSection)
    dialog: DialogSection = field(default_factory=DialogSection)
    sim: TwinConfig = field(default_factory=_twin)
    person: bool = False
    robot: str = "twin"
    tick_period_s: float = 0.02
    snapshot_every: int = 10
    segmented_f: float = 0.75

    def __post_init__(self) -> None:
        _require(isinstance(self.person, bool), "person", "true or false", self.person)
        try:
            key(Node.TREE, "alive", self.robot)  # the robot is a key expression segment
        except (TypeError, ValueError, AttributeError):
            raise ConfigError(
                f"robot must be letters, digits, '_' or '-', got {self.robot!r}"
            ) from None
        _check_numbers(self, "")


def _tuples(value: Any) -> Any:
    """A YAML sequence (of sequences) as a tuple (of tuples)."""
    if isinstance(value, (list, tuple)):
        return tuple(_tuples(v) for v in value)
    return value


#: Sections that moved, and where to: a file that still has them gets told.
_MOVED = {
    "push": "push.tracking is now perception.tracking, push.retry manipulation.retry",
}


def _optional_kind(annotation: Any) -> type[Any] | None:
    """The type of a field whose default is ``None`` (``float | None`` → float), from its
    annotation (a string under ``from __future__ import annotations``); None: not a scalar."""
    text = str(annotation).replace("Optional[", "").replace("]", "")
    first = text.split("|")[0].strip()
    kinds: dict[str, type[Any]] = {"float": float, "int": int, "str": str, "bool": bool}
    return kinds.get(first)


def _build(cls: type[Any], data: Any, source: str, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {where or 'top level'} must be a mapping, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        path = f"{where}.{name}".strip(".")
        if name not in fields:
            moved = _MOVED.get(path)
            raise ConfigError(
                f"{source}: unknown field {path}"
                + (f" ({moved})" if moved else f"; known: {', '.join(sorted(fields))}")
            )
        default = getattr(cls(), name)
        if value is None and "None" in str(fields[name].type):
            kwargs[name] = None  # a field that may be null (``float | None``)
        elif dataclasses.is_dataclass(default):
            kwargs[name] = _build(type(default), value, source, path)
            continue
        if isinstance(default, tuple):
            kwargs[name] = _tuples(value)
            _check_like(default, kwargs[name], source, path)
        elif default is None:
            kind = _optional_kind(fields[name].type)
            if value is None or kind is None:
                kwargs[name] = _tuples(value)
            else:
                kwargs[name] = _scalar(kind, value, source, path)
        elif isinstance(default, dict):
            raise ConfigError(f"{source}: {path} cannot be set in a file")
        else:
            kwargs[name] = _scalar(type(default), value, source, path)
        if default is None and value is None:
            continue
        if default is None or _numeric(default):
            rng = range_of(path, default)
            if not rng.allows(kwargs[name]):
                raise ConfigError(f"{source}: {path} must be {rng.rule()}, got {value!r}")
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # a section's own check, which names the field
        raise ConfigError(f"{source}: {exc}") from exc
    except (IntersegError, TypeError, ValueError) as exc:  # another package's section
        raise ConfigError(f"{source}: {where or 'top level'}: {exc}") from exc


def _check_like(default: tuple[Any, ...], value: Any, source: str, where: str) -> None:
    """A list read for the tuple field at ``where`` must be shaped like its ``default``:
    finite numbers (or text, where the default holds text), as deep, pairs where the default
    holds pairs, and as long as a default of two or three (a range, a point)."""

    def like(d: Any, v: Any) -> bool:
        if isinstance(d, tuple):
            if not isinstance(v, tuple) or not v:
                return False
            if len(d) in (2, 3) and not any(isinstance(x, tuple) for x in d) and len(v) != len(d):
                return False
            return all(like(d[min(i, len(d) - 1)], x) for i, x in enumerate(v))
        if isinstance(d, str):
            return isinstance(v, str)
        return _number(v) and (_whole(v) or not _whole(d))

    if not default or like(default, value):
        return
    raise ConfigError(
        f"{source}: {where} must be a list shaped like its default {_lists(default)} "
        f"(finite numbers), got {_lists(value)}"
    )


def _lists(value: Any) -> str:
    """A tuple (of tuples) written as the YAML list it came from."""
    if isinstance(value, tuple):
        return "[" + ", ".join(_lists(v) for v in value) + "]"
    return repr(value)


def _scalar(kind: type[Any], value: Any, source: str, where: str) -> Any:
    """A YAML scalar as the type of its field's default (``kind``); numbers written as text
    are read (YAML takes ``1e-3`` for a string), a bool is only ``true``/``false``, a whole
    number is not given as a fraction, a number is finite, a choice is one of its values."""
    if issubclass(kind, enum.Enum):
        choices = [str(m.value) for m in kind]
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(
                f"{source}: {where} must be one of {', '.join(choices)}, got {value!r}"
            )
        return kind(value)
    want = {bool: "true or false", int: "a whole number", float: "a number"}.get(kind, "text")
    if kind is bool or isinstance(value, bool):
        if kind is bool and isinstance(value, bool):
            return value
        raise ConfigError(f"{source}: {where} must be {want}, got {value!r}")
    if (
        isinstance(value, (dict, list, tuple))
        or value is None
        or (kind is int and isinstance(value, float) and not value.is_integer())
    ):
        raise ConfigError(f"{source}: {where} must be {want}, got {value!r}")
    try:
        out = kind(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: {where} must be {want}, got {value!r}") from None
    if kind is float and not math.isfinite(out):
        raise ConfigError(f"{source}: {where} must be a finite number, got {value!r}")
    return out


def load_config(path: str | Path | None) -> AppConfig:
    """Read an :class:`AppConfig` from a YAML file (``None``: the defaults).

    Raises:
        ConfigError: the file is missing, not YAML, names an unknown field, or holds a value
            out of its field's range (the message names the file and the field).
    """
    if path is None:
        return AppConfig()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the config file: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a text file (not UTF-8 at byte {exc.start})") from exc
    if len(text) > MAX_CONFIG_CHARS:
        raise ConfigError(
            f"{p}: a config file must be at most {MAX_CONFIG_CHARS} characters, got {len(text)}"
        )
    import yaml  # only a file needs the parser

    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    except RecursionError as exc:
        raise ConfigError(f"{p}: nested too deeply to be a config file") from exc
    try:
        cfg: AppConfig = _build(AppConfig, data, str(p), "")
    except RecursionError as exc:
        raise ConfigError(f"{p}: nested too deeply to be a config file") from exc
    return cfg
