"""Pictures of a segmentation: each segment tinted in the colour the robot calls it, outlined,
and labelled with its number and that name on the segment itself (centred on its pixel
farthest from its boundary, inside the image; moved to the nearest free spot when it would
cover another label, :func:`label_spots`).

One palette for every picture a person sees (``interseg segment``'s overlay, the report, the
viewer): a segment's tint is :data:`NAME_RGB` of its colour name — the name perception gives
it (:func:`perception.attributes.dominant_color`) and the dialog speaks — so the segment the
robot calls "red" is tinted red. A segment without a name is outlined in a neutral grey.
"""

from __future__ import annotations

import cv2
import numpy as np

#: The tint (RGB) of each colour name of :data:`perception.types.COLOR_NAMES`.
NAME_RGB: dict[str, tuple[int, int, int]] = {
    "red": (220, 30, 40),
    "orange": (245, 130, 20),
    "yellow": (250, 220, 20),
    "green": (40, 170, 60),
    "blue": (30, 90, 220),
    "purple": (140, 40, 180),
    "pink": (245, 120, 190),
    "brown": (140, 85, 40),
    "white": (250, 250, 250),
    "grey": (140, 140, 140),
    "black": (25, 25, 25),
}
#: The outline of a segment without a colour name.
NEUTRAL_RGB = (160, 160, 160)
#: Frames narrower than this are enlarged (whole times) so labels stay legible.
MIN_WIDTH = 560


def tint_of(name: str | None) -> tuple[int, int, int]:
    """The RGB tint of a colour name (neutral grey for none or an unknown one)."""
    return NAME_RGB.get(name or "", NEUTRAL_RGB)


def scale_for(width: int) -> int:
    """How many times a frame ``width`` pixels wide is enlarged for a picture."""
    return max(1, -(-MIN_WIDTH // max(width, 1)))


def overlay(
    rgb: np.ndarray,
    labels: np.ndarray,
    confident: dict[int, str] | None = None,
    moved: np.ndarray | None = None,
    names: dict[int, str] | None = None,
    alpha: float = 0.45,
    said: dict[int, str] | None = None,
) -> np.ndarray:
    """The frame with each segment tinted in its colour name's tint and labelled.

    Args:
        rgb: (H, W, 3) uint8 colour image.
        labels: (H, W) integer segment labels, 0 = none.
        confident: segment id → why it is trusted; trusted segments get a thick outline and
            a ``*`` after their number.
        moved: optional (H, W) bool pixels that moved in the last push (dashed white outline).
        names: segment id → colour name (:data:`NAME_RGB`); a segment without one is
            outlined in neutral grey and not tinted.
        alpha: weight of the tint.
        said: segment id → the words of its label after the number (default: its colour
            name), e.g. the robot's name for it ("front yellow").

    Returns:
        RGB uint8 image, the frame enlarged :func:`scale_for` times.
    """
    lab = np.asarray(labels)
    k = scale_for(lab.shape[1])
    base: np.ndarray = np.asarray(rgb, np.uint8)
    if k > 1:
        base = cv2.resize(base, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
        lab = cv2.resize(lab.astype(np.int32), None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
        if moved is not None:
            moved = cv2.resize(
                moved.astype(np.uint8), None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST
            ).astype(bool)
    img = base.astype(np.float32)
    confident = confident or {}
    names = names or {}
    ids = [int(i) for i in np.unique(lab) if i > 0]
    for sid in ids:
        if sid in names:
            m = lab == sid
            img[m] = (1 - alpha) * img[m] + alpha * np.asarray(tint_of(names[sid]), np.float32)
    out = np.ascontiguousarray(np.clip(img, 0, 255).astype(np.uint8))
    for sid in ids:
        m = (lab == sid).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        width = 3 if sid in confident else 1
        cv2.drawContours(out, contours, -1, (0, 0, 0), width + 2)
        cv2.drawContours(out, contours, -1, tint_of(names.get(sid)), width)
    if moved is not None and moved.any():
        contours, _ = cv2.findContours(
            moved.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
        )
        cv2.drawContours(out, contours, -1, (0, 0, 0), 4)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 2)
    said = said or {}
    texts = {
        sid: f"{sid}{'*' if sid in confident else ''} {said.get(sid, names.get(sid, ''))}".strip()
        for sid in ids
    }
    for sid, (x, y) in label_spots(lab, texts).items():
        _label(out, texts[sid], x, y, tint_of(names.get(sid)))
    return out


def label_spots(labels: np.ndarray, texts: dict[int, str]) -> dict[int, tuple[int, int]]:
    """Where each segment's label is centred: at its :func:`label_anchor` when the label
    covers no label placed before it (in ``texts``' order), else at the nearest spot that
    covers none — on the segment when one is free, else beside it — so that no two labels
    overlap while the image has room for them (none left: the anchor).

    Args:
        labels: (H, W) integer segment labels, 0 = none (the picture's size).
        texts: segment id → its label's text.
    """
    lab = np.asarray(labels)
    placed: list[tuple[int, int, int, int]] = []
    out: dict[int, tuple[int, int]] = {}
    for sid, text in texts.items():
        mask = lab == sid
        if not mask.any():
            continue
        x, y = _free_spot(text, *label_anchor(mask), mask, placed)
        placed.append(label_box(text, x, y, lab.shape))
        out[sid] = (x, y)
    return out


def _free_spot(
    text: str, x: int, y: int, mask: np.ndarray, placed: list[tuple[int, int, int, int]]
) -> tuple[int, int]:
    """The centre nearest (x, y) of a label ``text`` that covers no box of ``placed``, on a
    grid of half a label height over the whole image; a centre on ``mask`` ((H, W) bool) is
    preferred to one off it by three label heights (a label near its segment but on another
    is read as the other's); (x, y) when every spot is taken."""
    x0, y0, x1, y1 = label_box(text, x, y, mask.shape)
    if not placed or _free(np.array([[x0, y0, x1, y1]]), placed)[0]:
        return x, y
    bw, bh = x1 - x0, y1 - y0
    h, w = mask.shape[:2]
    step = max(2, bh // 2)
    gx, gy = np.meshgrid(
        np.arange(0, max(1, w - bw + 1), step), np.arange(0, max(1, h - bh + 1), step)
    )
    boxes = np.stack([gx.ravel(), gy.ravel(), gx.ravel() + bw, gy.ravel() + bh], axis=1)
    free = _free(boxes, placed)
    if not free.any():
        return x, y
    boxes = boxes[free]
    cx, cy = boxes[:, 0] + bw // 2, boxes[:, 1] + bh // 2
    on = mask[np.clip(cy, 0, h - 1), np.clip(cx, 0, w - 1)]
    cost = np.hypot(cx - x, cy - y) + np.where(on, 0.0, 3.0 * bh)
    k = int(np.argmin(cost))
    return int(cx[k]), int(cy[k])


def _free(boxes: np.ndarray, placed: list[tuple[int, int, int, int]]) -> np.ndarray:
    """(N,) bool: which of ``boxes`` ((N, 4) x0, y0, x1, y1) intersect none of ``placed``."""
    p = np.asarray(placed, np.int64).reshape(-1, 4)
    hit = (
        (boxes[:, None, 0] < p[None, :, 2])
        & (p[None, :, 0] < boxes[:, None, 2])
        & (boxes[:, None, 1] < p[None, :, 3])
        & (p[None, :, 1] < boxes[:, None, 3])
    )
    return np.asarray(~hit.any(axis=1))


def label_anchor(mask: np.ndarray) -> tuple[int, int]:
    """(x, y) pixel of ``mask`` ((H, W) bool, not empty) farthest from its boundary: inside
    the segment even when it is concave, thin or in pieces (then in its widest piece), where
    its label is centred. The image's edge counts as boundary, so the point stays in view.
    Of the pixels (nearly) that far in — a bar's whole midline — the one nearest their
    middle, so a long segment's label is at its middle, not at one end."""
    m = np.pad(np.asarray(mask, np.uint8), 1)
    d = cv2.distanceTransform(m, cv2.DIST_L2, 3)[1:-1, 1:-1]
    rows, cols = np.nonzero(d >= float(d.max()) - 0.5)
    k = int(np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2))
    return int(cols[k]), int(rows[k])


def label_box(text: str, x: int, y: int, shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the label ``text`` centred on (x, y), shifted to lie inside an
    image of ``shape`` (a label wider than the image starts at its left edge)."""
    (tw, th), base = cv2.getTextSize(text, *_FONT)
    h, w = shape[:2]
    box_w, box_h = tw + th + 10, th + base + 6
    x0 = min(max(0, x - box_w // 2), max(0, w - box_w))
    y0 = min(max(0, y - box_h // 2), max(0, h - box_h))
    return x0, y0, x0 + box_w, y0 + box_h


_FONT = (cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)


def _label(img: np.ndarray, text: str, x: int, y: int, swatch: tuple[int, int, int]) -> None:
    """``text`` on a dark box centred on (x, y) (moved inside the image), a swatch of the
    tint first."""
    font, scale, thick = _FONT
    (_, th), base = cv2.getTextSize(text, font, scale, thick)
    x, y, x1, y1 = label_box(text, x, y, img.shape)
    box_w, box_h = x1 - x, y1 - y
    cv2.rectangle(img, (x, y), (x + box_w, y + box_h), (20, 20, 20), -1)
    cv2.rectangle(img, (x + 3, y + 3), (x + 3 + th, y + box_h - 3), swatch, -1)
    org = (x + th + 7, y + box_h - base - 3)
    cv2.putText(img, text, org, font, scale, (255, 255, 255), thick, cv2.LINE_AA)


def frame_picture(rgb: np.ndarray, moved: np.ndarray | None = None) -> np.ndarray:
    """The camera frame as seen (enlarged like :func:`overlay`), with what moved in the last
    push outlined in white when ``moved`` (H, W) bool is given."""
    empty = np.zeros(np.asarray(rgb).shape[:2], np.int32)
    return overlay(rgb, empty, moved=moved)


def png_bytes(rgb: np.ndarray) -> bytes:
    """PNG encoding of an (H, W, 3) uint8 RGB image."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError(f"cannot encode an image of shape {rgb.shape} as PNG")
    return bytes(buf.tobytes())
