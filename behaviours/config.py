"""Configuration of the application and of every node: budgets, the ask-or-push policy,
timeouts, safety, and one section per package whose node has tunables (``perception``,
``manipulation``, ``dialog``, ``sim``).

Frozen dataclasses; :func:`load_config` reads a YAML file (keys as the field names, nested
sections as nested mappings; ``docs/config.md`` shows the format) and the CLI overrides single
fields with :func:`dataclasses.replace`. Every number has a range
(:mod:`behaviours.config_ranges`: listed by dotted field name, else the rule for shares of a
whole, else the rule for tuning parameters). The sections check their fields against it when
they are made; the loader checks every field of every section, and its errors name the file and
the dotted field. The same file configures ``interseg explore``, every ``interseg serve``
node and the eval commands.

Over 500 lines because the whole file format is read in this one module: the application's
sections, the node sections that gather each package's own classes, and the loader that builds
and checks them from a file.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from behaviours.config_ranges import (
    MAX_CONFIG_CHARS,
    MAX_WORD_DELAY_S,
    check_numbers,
    is_number,
    is_numeric,
    is_point,
    is_whole,
    range_of,
    require,
)
from behaviours.lazy_fields import BuiltWhenRead, section_summary
from bus.errors import ConfigError, IntersegError
from bus.keys import Node, key
from bus.limits import MAX_WORLD_COORD_M

if TYPE_CHECKING:
    import numpy as np

    from manipulation.push_ask import RetryConfig
    from manipulation.push_types import PushConfig
    from manipulation.service import ManipulationServiceConfig
    from perception.push.session import PushTrackingConfig
    from perception.segment import SegmentConfig
    from sim.twin_config import TwinConfig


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
        check_numbers(self, "policy")
        require(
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
        check_numbers(self, "budget")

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
        check_numbers(self, "timeouts")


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
        check_numbers(self, "safety")  # max_force_N: at most the bus's largest move limit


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
            require(
                is_point(corner),
                f"workspace.{name}",
                f"[x, y, z], metres, each within {MAX_WORLD_COORD_M:g} of the origin",
                corner,
            )
        require(
            all(lo < hi for lo, hi in zip(self.min_world, self.max_world, strict=True)),
            "workspace.max_world",
            "above workspace.min_world on every axis",
            self.max_world,
        )
        check_numbers(self, "workspace")
        require(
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
        require(
            is_number(off) and 0 <= off <= 0.5,
            "manipulation.tool_offset_m",
            "metres in [0, 0.5]",
            off,
        )
        for name in ("move_timeout_s", "state_timeout_s"):
            v = getattr(self, name)
            require(is_number(v) and v > 0, f"manipulation.{name}", "seconds > 0", v)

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
        require(isinstance(self.voice, bool), "dialog.voice", "true or false", self.voice)
        d = self.word_delay_s
        require(
            is_number(d) and 0 <= d <= MAX_WORD_DELAY_S,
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
        require(isinstance(self.person, bool), "person", "true or false", self.person)
        try:
            key(Node.TREE, "alive", self.robot)  # the robot is a key expression segment
        except (TypeError, ValueError, AttributeError):
            raise ConfigError(
                f"robot must be letters, digits, '_' or '-', got {self.robot!r}"
            ) from None
        check_numbers(self, "")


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
            continue
        if dataclasses.is_dataclass(default):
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
        if default is None or is_numeric(default):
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
        return is_number(v) and (is_whole(v) or not is_whole(d))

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
