"""Messages of the dialog service (``dialog/ask``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from bus.acts import DialogAct, ObjectRef
from bus.codec import message


@message(version=1)
@dataclass
class AskRequest:
    """Say a robot act to the person and return their answer.

    Attributes:
        act: the scene analysis' act (segments by id).
        scene: the current segments (id, colour, place), so the dialog can describe them;
            empty keeps the scene of the previous request.
        answer_timeout_s: silence after which the reply is ``NoAnswer``, seconds.
    """

    act: DialogAct
    scene: list[ObjectRef] = field(default_factory=list)
    answer_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        if not self.answer_timeout_s > 0:
            raise ValueError(f"answer_timeout_s must be > 0, got {self.answer_timeout_s}")


@message(version=1)
@dataclass
class SaidTurn:
    """One line of the conversation as it happened.

    Attributes:
        speaker: ``robot`` or ``user``.
        text: the robot's words as delivered (a cut-off ends "…"), or the person's words.
        act: the act said or understood; ``None`` for a person's turn the robot did not
            understand.
        t_unix: when it was said, Unix seconds.
    """

    speaker: str
    text: str
    act: DialogAct | None = None
    t_unix: float = 0.0


@message(version=1)
@dataclass
class AskReply:
    """The reply of ``dialog/ask``.

    Attributes:
        answer: the person's act for the scene analysis (``NoAnswer``: none).
        said: every line of the exchange, the robot's and the person's, including the
            turns the robot did not understand and its clarifying questions.
        gave_up: the dialog gave up on the question ("sorry, I will leave it as it is").
    """

    answer: DialogAct
    said: list[SaidTurn] = field(default_factory=list)
    gave_up: bool = False
