"""Three references said together in a merge answer are all merged ("merge the red one and the
blue one and the green one"; "the red, the blue and the green one"), issue #33."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef

sys.path.insert(0, str(Path(__file__).parent))


def _session():  # type: ignore[no-untyped-def]
    from test_shared_colours import _boxes_in_a_row

    from dialog.session import DialogSession
    from perception.attributes import scene_refs

    blue, red, green = (0.1, 0.2, 0.9), (0.85, 0.1, 0.1), (0.1, 0.7, 0.1)
    # 1, 3, 4 blue, 2 red, 5 green
    seg = _boxes_in_a_row([blue, red, blue, blue, green], [-0.4, -0.25, -0.1, 0.1, 0.3])
    session = DialogSession()
    scene = DialogAct(ActKind.SCENE, objects=scene_refs(seg))
    ask = DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)])
    question = session.from_analysis([scene, ask])[-1]
    session.delivered(question)
    return session


def _merged(answer: str) -> list[list[int | None]]:
    turn = _session().hear_text(answer)
    return [[o.id for o in a.objects] for a in turn.to_analysis if a.kind == ActKind.ASSERT_MERGE]


@pytest.mark.parametrize(
    ("answer", "ids"),
    [
        ("no, merge the red one and the green one and the middle blue one", [2, 5, 3]),
        ("the red one and the green one and the rightmost blue one are one object", [2, 5, 4]),
        ("no, the red, the green and the middle blue one", [2, 5, 3]),
        ("merge the middle blue one and the blue one on the right and the red one", [3, 4, 2]),
        ("no, uh, the red one, the green one and the blue one on the left", [2, 5, 1]),
    ],
)
def test_every_one_of_three_coordinated_references_is_merged(answer: str, ids: list[int]) -> None:
    assert _merged(answer) == [ids], answer


@pytest.mark.parametrize(
    ("answer", "ids"),
    [
        ("no, merge the red one and the green one", [[2, 5]]),
        ("the red and the green one are one object", [[2, 5]]),
        # a pair, then a reference with something of its own said about it
        ("merge the red one and the green one but not the middle blue one", [[2, 5]]),
    ],
)
def test_a_pair_stays_a_pair(answer: str, ids: list[list[int]]) -> None:
    assert _merged(answer) == ids, answer


def test_the_speaking_person_names_all_of_a_merge_of_three() -> None:
    from test_shared_colours import _boxes_in_a_row

    from dialog.simulated_speaker import SimulatedSpeaker, SpeakerConfig
    from perception.attributes import scene_refs

    blue, red = (0.1, 0.2, 0.9), (0.85, 0.1, 0.1)
    seg = _boxes_in_a_row([blue, blue, blue, red], [-0.4, -0.25, -0.1, 0.1])
    refs = scene_refs(seg)
    intended = DialogAct(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=i) for i in (1, 2, 4)])
    for seed in range(4):
        said = SimulatedSpeaker(SpeakerConfig(seed=seed)).say(intended, None, refs, plain=True)
        assert said.count(" and ") == 2, said
