"""Whether perception.comoving calls a same-coloured neighbour pushed along by the object MOVED.

A 4 cm yellow box is pushed 15 cm along -x; a yellow neighbour 1 cm beside it is pushed along
and slides 0–4 cm less. Prints the shares ``moved_shares`` gives and the verdict for each
slide, without and with the object's own points after the push (``object_after``: where the
object was, no other point is explained by its motion).
Run: ``PYTHONPATH=. python bench/probe_comoving_pushed_along.py``.
"""

from __future__ import annotations

import numpy as np

from perception.comoving import MotionEvidence, chromaticity, comoving, moved_shares

YELLOW = (0.9, 0.75, 0.1)


def _box(x0: float, w: float) -> tuple[np.ndarray, np.ndarray]:
    """The top face (5 mm grid, 3 cm up, 4 cm deep) of a box from x0 to x0 + w: points, rgb."""
    xs, ys = np.meshgrid(np.arange(x0, x0 + w - 1e-9, 0.005), np.arange(0.0, 0.04 - 1e-9, 0.005))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.03)], axis=1)
    return pts, np.tile(np.asarray(YELLOW), (len(pts), 1))


def main() -> None:
    obj, c_obj = _box(0.0, 0.04)
    nb, c_nb = _box(-0.04, 0.03)
    T = np.eye(4)
    T[0, 3] = -0.15
    ev = MotionEvidence(np.vstack([obj, nb]), chromaticity(np.vstack([c_obj, c_nb])), T)
    obj_after = obj @ T[:3, :3].T + T[:3, 3]
    for lag in (0.0, 0.005, 0.01, 0.015, 0.02, 0.04):
        after = nb + np.array([-0.15 + 0.01 + lag, 0.0, 0.0])
        for own in (None, obj_after):
            shares = moved_shares(after, chromaticity(c_nb), ev, own)
            said = comoving(after, chromaticity(c_nb), ev, object_after=own)
            print(
                f"neighbour slid {0.14 - lag:.3f} m (object 0.15 m), object's points "
                f"{'unknown' if own is None else 'known  '}: moved/stayed "
                f"({shares[0]:.2f}, {shares[1]:.2f}): {said.name}"
            )


if __name__ == "__main__":
    main()
