"""The box test of recognition: the surface of the object's colours that a match lies on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from perception.push.cloud import fit_support_plane, organise
from perception.push.descriptor import DescriptorConfig, learn, recognise
from perception.push.synthetic import SyntheticBox

from . import push_scenes as ps


def test_a_few_pixels_of_a_touching_neighbour_in_the_mask_do_not_join_it_to_the_match() -> None:
    blue = SyntheticBox((0.0, 0.0), (0.06, 0.06, 0.06), 0.0, (40, 60, 200))
    red = SyntheticBox((0.06, 0.0), (0.06, 0.06, 0.06), 0.0, (200, 40, 40))  # touching it
    frame = ps.scene([blue, red])
    cloud = organise(frame)
    labels = ps.lab(frame).reshape(-1)
    # the learning mask holds the blue box and a few (4 %) of the red box's pixels, along
    # the edge where the boxes touch
    on_red = np.flatnonzero((labels == 2) & cloud.valid)
    on_red = on_red[np.argsort(cloud.points_world[on_red, 0])]
    n_blue = int(((labels == 1) & cloud.valid).sum())
    mask = labels == 1
    mask[on_red[: int(0.04 * n_blue)]] = True
    model = learn(cloud, mask)
    cfg = DescriptorConfig()
    r = recognise(model, cloud, fit_support_plane(cloud), cfg)
    assert r.found and r.check is not None and r.check.outside <= cfg.max_outside
    # with every learned colour the red box is part of the surface, larger than the box
    old = recognise(model, cloud, fit_support_plane(cloud), replace(cfg, box_colour_mass=1.0))
    assert not old.found and old.check is not None and old.check.outside > cfg.max_outside
