"""Every segment of a crowded colour group has a name: its order from the nearer end of the
group ("the second blue segment from the left"), said by the robot and understood typed, in
the speech grammar and from the simulated speaker (issue #33)."""

from __future__ import annotations

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef
from perception.attributes import distinguishing_refs


def _row(n: int, step: float = 0.1, colour: str = "blue"):  # type: ignore[no-untyped-def]
    return [(k + 1, colour, [], (step * k, 0.0), 1e-3) for k in range(n)]


def test_eight_of_one_colour_in_a_row_each_have_a_name_of_their_own() -> None:
    refs = distinguishing_refs([*_row(8), (9, "red", [], (1.0, 0.0), 1e-3)])
    places = [r.place for r in refs[:8]]
    assert places == [
        "leftmost",
        "second from the left",
        "third from the left",
        "fourth from the left",
        "fourth from the right",
        "third from the right",
        "second from the right",
        "rightmost",
    ]
    assert refs[8].place is None and refs[8].among is None


def test_a_rank_too_close_to_its_neighbour_is_no_ordinal() -> None:
    # segments 3 and 4 stand 1 cm apart: neither rank is clear, the others' still are
    segs = [(1, "brown", [], (0.0, 0.0), 1e-3), (2, "brown", [], (0.1, 0.0), 1e-3)]
    segs += [(3, "brown", [], (0.2, 0.0), 1e-3), (4, "brown", [], (0.21, 0.0), 1e-3)]
    segs += [(5, "brown", [], (0.4, 0.0), 1e-3), (6, "brown", [], (0.5, 0.0), 1e-3)]
    refs = distinguishing_refs(segs)
    assert refs[1].place == "second from the left" and refs[4].place == "second from the right"
    assert refs[2].place is None and refs[3].place is None
    # a row along the view (same x) has no order from the left at all
    deep = distinguishing_refs([(k, "blue", [], (0.0, 0.1 * k), 1e-3) for k in range(1, 6)])
    assert not any(" from the " in (r.place or "") for r in deep)


def test_a_size_or_scene_word_that_tells_it_is_kept_and_the_ordinal_is_also_understood() -> None:
    segs = _row(5)
    segs[1] = (2, "blue", [], (0.1, 0.0), 9e-3)  # by far the biggest
    refs = distinguishing_refs(segs)
    assert refs[1].size == "biggest" and refs[1].place is None
    assert "second from the left" in (refs[1].among or [])
    from dialog.refs import describes

    said = ObjectRef(color="blue", place="second from the left")
    assert [r.id for r in refs if describes(said, r)] == [2]
    # without the colour the ordinal is not the group's
    assert not describes(ObjectRef(place="second from the left"), refs[3])


def _scene():  # type: ignore[no-untyped-def]
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_shared_colours import _boxes_in_a_row

    blue, red = (0.1, 0.2, 0.9), (0.85, 0.1, 0.1)
    return _boxes_in_a_row([blue] * 6 + [red], [-0.4 + 0.1 * k for k in range(6)] + [0.4])


def _asked(sid_pair: tuple[int, int]):  # type: ignore[no-untyped-def]
    from dialog.session import DialogSession
    from perception.attributes import scene_refs

    seg = _scene()
    session = DialogSession()
    scene = DialogAct(ActKind.SCENE, objects=scene_refs(seg))
    ask = DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=s) for s in sid_pair])
    question = session.from_analysis([scene, ask])[-1]
    session.delivered(question)
    return session, question, seg


def test_the_robot_says_the_ordinal_around_the_colour() -> None:
    _, question, _ = _asked((2, 5))
    assert question.text == (
        "Are the second blue segment from the left and the second blue segment from the right"
        " one object?"
    ), question.text


@pytest.mark.parametrize(
    ("answer", "ids"),
    [
        ("no, merge the third blue one from the left and the red one", [3, 7]),
        ("the blue one third from the right and the red one are one object", [4, 7]),
        ("no, the second blue segment from the right and the red one", [5, 7]),
        ("no, the red one and the third blue box from the left side", [7, 3]),
        ("merge the blue one that is second from the left with the red one", [2, 7]),
    ],
)
def test_an_answer_naming_a_segment_by_its_order_is_about_that_segment(
    answer: str, ids: list[int]
) -> None:
    session, _, _ = _asked((1, 2))
    turn = session.hear_text(answer)
    merges = [a for a in turn.to_analysis if a.kind == ActKind.ASSERT_MERGE]
    assert len(merges) == 1, (answer, turn.to_analysis, [u.text for u in turn.utterances])
    assert [o.id for o in merges[0].objects] == ids, answer


def test_the_speech_grammar_has_the_robot_s_ordinal_phrase() -> None:
    from dialog.grammar import DEFAULT_GRAMMAR

    jsgf = DEFAULT_GRAMMAR.to_jsgf()
    for words in ("second <color>", "third <color>", "fourth <color>", "from the right"):
        assert words in jsgf, words


def test_the_speaking_person_names_every_segment_of_a_crowded_colour_and_is_understood() -> None:
    from behaviours.commands.ask import nameable_segments
    from dialog.simulated_speaker import SimulatedSpeaker, SpeakerConfig
    from perception.attributes import scene_refs

    session, _, seg = _asked((1, 2))
    assert nameable_segments(seg) == set(range(1, 8))
    refs = scene_refs(seg)
    for seed in range(4):
        for sid in (3, 4, 5):
            said = SimulatedSpeaker(SpeakerConfig(seed=seed)).describe(sid, refs, None)
            assert sid == 4 or " from the " in said, said  # 4 is the scene's middle one
            turn = session.hear_text(f"no, merge {said} and the red one")
            merges = [a for a in turn.to_analysis if a.kind == ActKind.ASSERT_MERGE]
            assert [[o.id for o in m.objects] for m in merges] == [[sid, 7]], said
