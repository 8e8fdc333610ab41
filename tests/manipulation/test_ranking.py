"""The ranking of candidate pushes decides in the documented order of its fields."""

from __future__ import annotations

import dataclasses

import numpy as np

from manipulation.candidates import Candidate, Clearance
from manipulation.push_types import PushConfig, PushTarget
from manipulation.ranking import PushRank, Ranking, ranked

#: the documented priorities, first decides first (see manipulation.ranking)
ORDER = (
    "avoided",
    "hidden",
    "unturned",
    "path_blocked",
    "tipping",
    "out_of_reach_steps",
    "lowering_steps",
    "turned",
    "tilt_rank",
    "sweep_blocked",
    "short",
    "deviation_rad",
    "level",
)

BEST = PushRank(False, False, False, False, False, 0, 0, False, 0, False, False, 0.0, 0)


def _worse(name: str) -> object:
    value = getattr(BEST, name)
    return True if isinstance(value, bool) else value + 1


def test_the_fields_are_the_documented_priorities_in_order() -> None:
    assert tuple(f.name for f in dataclasses.fields(PushRank)) == ORDER


def test_each_priority_outweighs_every_later_one() -> None:
    for i, name in enumerate(ORDER):
        worse_here = dataclasses.replace(BEST, **{name: _worse(name)})
        worse_after = dataclasses.replace(BEST, **{n: _worse(n) for n in ORDER[i + 1 :]})
        assert worse_after < worse_here, name
        assert sorted([worse_here, worse_after]) == [worse_after, worse_here]


def _candidate(direction: tuple[float, float], deviation: float, tcp_z: float, **clear: bool):  # type: ignore[no-untyped-def]
    """A candidate push of the box below in ``direction``, the TCP ``tcp_z`` above the table."""
    d = np.array([direction[0], direction[1], 0.0])
    start = np.array([0.5, 0.0, tcp_z]) - 0.1 * d
    pre, end = start + np.array([0.0, 0.0, 0.3]), start + 0.2 * d
    moved = np.array([0.5, 0.0, 0.1]) + 0.15 * d
    return Candidate(d, deviation, pre, start, end, moved, 0.0, 0.15, Clearance(**clear))


#: a tall box on the table (z = 0): 4 cm deep along x, 12 cm along y, 20 cm high
TALL = PushTarget(np.array([0.48, -0.06, 0.0]), np.array([0.52, 0.06, 0.2]))


def _ranked(found: list[Candidate], **cfg: object) -> list[Candidate]:
    return ranked(found, TALL, [], PushConfig(keep_pushable=False, **cfg), 0.0)  # type: ignore[arg-type]


def test_a_push_that_would_tip_the_object_comes_after_one_that_slides_it() -> None:
    """Pushed 8 cm high along its 4 cm depth the box tips (0.5 × 8 > 2 cm); along its 12 cm
    side it slides (0.5 × 8 < 6 cm), though that direction turns further from the centre."""
    across = _candidate((1.0, 0.0), 0.0, 0.08)
    along = _candidate((0.0, 1.0), np.pi / 2, 0.08)
    rank = Ranking(TALL, [], PushConfig(keep_pushable=False), 0.0)
    assert rank.tips(across) and not rank.tips(along)
    assert _ranked([across, along]) == [along, across]
    assert not rank.tips(_candidate((1.0, 0.0), 0.0, 0.03))  # pushed low it slides
    assert _ranked([across, along], tip_friction=0.0) == [across, along]  # off: by the turn


def test_a_free_path_comes_before_a_shallower_lowering_or_the_preferred_tilt() -> None:
    """The object pushed into a neighbour moves the neighbour with it: a push with a free path
    is taken though its hand is lowered nearer another object."""
    into = _candidate((0.0, 1.0), 0.0, 0.03, path=True)
    free = dataclasses.replace(
        _candidate((0.0, -1.0), np.pi, 0.03), clearance=Clearance(lowering_depth_m=0.03)
    )
    assert _ranked([into, free]) == [free, into]


def test_a_push_turns_from_a_direction_under_which_the_object_moved_with_another() -> None:
    """The second push of a hypothesis turns at least 45° from the first: 22.5° from it is
    ranked after 67.5°, though it turns less from the centre; 45° (not within) is not."""
    near = _candidate((np.cos(np.pi / 8), np.sin(np.pi / 8)), 0.0, 0.03)
    far = _candidate((np.cos(3 * np.pi / 8), np.sin(3 * np.pi / 8)), np.pi / 4, 0.03)
    assert _ranked([near, far]) == [near, far]
    assert _ranked([near, far], turn_from_world=((1.0, 0.0),)) == [far, near]
    at45 = _candidate((np.cos(np.pi / 4), np.sin(np.pi / 4)), np.pi / 8, 0.03)
    assert not Ranking.within(at45, ((1.0, 0.0),), np.pi / 4 - 1e-6)
    assert Ranking.within(near, ((1.0, 0.0),), np.pi / 4)
