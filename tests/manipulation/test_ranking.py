"""The ranking of candidate pushes decides in the documented order of its fields."""

from __future__ import annotations

import dataclasses

from manipulation.ranking import PushRank

#: the documented priorities, first decides first (see manipulation.ranking)
ORDER = (
    "avoided",
    "hidden",
    "out_of_reach_steps",
    "lowering_steps",
    "turned",
    "tilt_rank",
    "path_blocked",
    "sweep_blocked",
    "short",
    "deviation_rad",
    "level",
)

BEST = PushRank(False, False, 0, 0, False, 0, False, False, False, 0.0, 0)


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
