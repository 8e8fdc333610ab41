"""Small scenes, a fake re-segmentation, and short dialog drivers for the dialog tests."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from bus.acts import DialogAct, ObjectRef, Relation
from perception.analysis import relation_axes
from perception.segment import make_segmentation
from perception.types import SceneCloud, Segmentation

if TYPE_CHECKING:
    from dialog.interpreter import Interpreter

RGB = {
    "green": (0.1, 0.7, 0.1),
    "yellow": (0.95, 0.85, 0.1),
    "red": (0.85, 0.1, 0.1),
    "blue": (0.1, 0.2, 0.9),
}


def _box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def fake_segmentation(colors: list[str]) -> Segmentation:
    """Segments left to right, one per colour; the last holds two tall boxes side by side."""
    pts, cols, labels = [], [], []
    for k, c in enumerate(colors):
        x0 = -0.3 + 0.25 * k
        boxes = [_box((x0, 0.0, 0.0), (0.06, 0.06, 0.06))]
        if k == len(colors) - 1:
            boxes = [
                _box((x0, 0.0, 0.0), (0.05, 0.05, 0.14)),
                _box((x0 + 0.06, 0.0, 0.0), (0.05, 0.05, 0.14)),
            ]
        for b in boxes:
            pts.append(b)
            cols.append(np.tile(RGB[c], (len(b), 1)))
            labels.append(np.full(len(b), k + 1))
    p = np.concatenate(pts)
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # camera looks along +y
    T[:3, 3] = [0.0, -0.8, 0.5]
    cloud = SceneCloud(
        points_world=p,
        colors=np.concatenate(cols).astype(np.float32),
        pixel_index=np.arange(len(p), dtype=np.int64),
        image_shape=(1, len(p)),
        plane=np.array([0.0, 0.0, 1.0, 0.0]),
        T_world_cam=T,
    )
    return make_segmentation(cloud, np.concatenate(labels).astype(np.int32))


class FakeOps:
    """Re-segmentation by a median cut along the relation's axis; merge relabels."""

    def split(self, seg: Segmentation, segment_id: int, n: int, relation: Relation) -> Segmentation:
        axis = relation_axes(seg)[relation]
        labels = seg.labels.copy()
        m = labels == segment_id
        t = seg.cloud.points_world[m] @ axis
        idx = np.flatnonzero(m)
        labels[idx[t > np.median(t)]] = labels.max() + 1
        return make_segmentation(seg.cloud, labels)

    def merge(self, seg: Segmentation, a: int, b: int) -> Segmentation:
        labels = seg.labels.copy()
        labels[labels == b] = a
        _, inv = np.unique(labels, return_inverse=True)
        return make_segmentation(seg.cloud, (inv + 1).astype(np.int32))

    def add(self, seg: Segmentation, n_total: int) -> Segmentation:
        return seg


@functools.cache
def _interpreter() -> Interpreter:
    from dialog.interpreter import Interpreter

    return Interpreter()


def act_after(robot: DialogAct, text: str) -> tuple[str, dict[str, object]] | None:
    """The contextualized act (kind, arguments) of ``text`` said after the robot's ``robot``
    (8 segments in the scene); None when not understood."""
    from dialog.contextualizer import Contextualizer
    from dialog.grammar import tokenize

    c = Contextualizer()
    c.robot_said(robot, 8, 8, 8)
    act = c.contextualize(_interpreter().interpret(tokenize(text)), text)
    return (act.kind.value, act.args()) if act is not None else None


def session_turns(
    scene: list[ObjectRef], question: DialogAct, answers: list[str]
) -> list[tuple[list[str], list[DialogAct]]]:
    """(what the robot said, what went to the analysis) after each of ``answers``, in a dialog
    session that named the segments ``scene`` and asked ``question``."""
    from bus.acts import ActKind
    from dialog.session import DialogSession

    s = DialogSession()
    for u in s.from_analysis([DialogAct(ActKind.SCENE, objects=scene), question]):
        s.delivered(u)
    out = []
    for a in answers:
        t = s.hear_text(a)
        for u in t.utterances:
            s.delivered(u)
        out.append(([u.text for u in t.utterances], t.to_analysis))
    return out
