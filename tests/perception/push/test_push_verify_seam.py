"""The seam between an object's own colours and a foreign part: what decides that the part is a
face of the object or a touching neighbour."""

from __future__ import annotations

import numpy as np

from perception.push.surface import unenclosed_foreign

from .test_push_follow import _two_part_graph


def test_a_foreign_part_joined_at_a_ridge_but_meeting_the_object_in_a_valley_is_cut() -> None:
    # one noisy ridge pair joins the neighbour; its seam is more valley than ridge (the
    # valley share alone, 2 of 4, is not tested here: max_seam_valley 1)
    nodes, i, j, ridge, own = _two_part_graph()
    seam_i = np.array([3, 11, 19, 27])
    valley = np.array([False, True, True, False])
    foreign = ~own
    for seam_ridge, dropped in (
        (np.array([True, False, False, False]), True),  # 1 ridge, 2 valley pairs: touching
        (np.array([True, True, False, True]), False),  # 3 ridge, 2 valley: another face
        (None, False),  # the rule off: any ridge pair joins
    ):
        drop = unenclosed_foreign(
            nodes, i, j, ridge, own, (4, 8), 0.5, (seam_i, seam_i + 1, valley), 1.0, seam_ridge
        )
        assert bool(drop[foreign].all()) is dropped and not drop[own].any(), seam_ridge


def test_a_foreign_part_meeting_the_object_mostly_at_a_depth_jump_is_cut() -> None:
    # joined at a ridge pair, its 4 seam pairs without a jump are no valley; the other pairs
    # between the two colours are depth jumps (a neighbour beside the object, not its face)
    nodes, i, j, ridge, own = _two_part_graph()
    seam_i = np.array([3, 11, 19, 27])
    seam = (seam_i, seam_i + 1, np.zeros(4, dtype=bool))
    foreign = ~own
    jumps = (np.array([3, 11, 19, 11, 19]), np.array([12, 20, 28, 4, 12]))
    for n_jumps, limit, min_part, dropped in (
        (5, 0.5, 0, True),  # 5 of 9 pairs are jumps
        (3, 0.5, 0, False),  # 3 of 7
        (5, 1.0, 0, False),  # the rule off
        (5, 0.5, 17, False),  # the part (16 pixels) too small to tell
    ):
        drop = unenclosed_foreign(
            nodes, i, j, ridge, own, (4, 8), 0.5, seam, 0.4, None,
            (jumps[0][:n_jumps], jumps[1][:n_jumps]), limit, min_part,
        )  # fmt: skip
        assert bool(drop[foreign].all()) is dropped and not drop[own].any(), (n_jumps, min_part)
