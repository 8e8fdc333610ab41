"""Crease features of a segment: valleys inside it, convex parts, smooth and valley seams."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from perception.crease_features import CREASE_FEATURES, crease_features
from perception.features import FEATURE_NAMES, all_segment_features
from perception.types import SceneCloud

VIEW = np.array([0.6, 0.5, 0.8])
STEP = 0.005
RNG_SEED = 3
VALLEY, CONVEX, SMOOTH, VSEAM = range(4)


def face(origin: tuple[float, ...], u: tuple[float, ...], v: tuple[float, ...]) -> np.ndarray:
    """Points on the parallelogram origin + a·u + b·v (a, b in 0…1), STEP apart."""
    o, u_, v_ = (np.asarray(x, dtype=np.float64) for x in (origin, u, v))
    na = max(round(float(np.linalg.norm(u_)) / STEP), 1)
    nb = max(round(float(np.linalg.norm(v_)) / STEP), 1)
    a, b = np.meshgrid(np.linspace(0, 1, na + 1), np.linspace(0, 1, nb + 1), indexing="ij")
    return o + a.reshape(-1, 1) * u_ + b.reshape(-1, 1) * v_


def visible_box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    """The top and the +x and +y sides of a box (what a camera at VIEW sees)."""
    x, y, z = lo
    dx, dy, dz = size
    return np.concatenate(
        [
            face((x, y, z + dz), (dx, 0, 0), (0, dy, 0)),
            face((x + dx, y, z), (0, dy, 0), (0, 0, dz)),
            face((x, y + dy, z), (dx, 0, 0), (0, 0, dz)),
        ]
    )


def jitter(points: np.ndarray, seed: int = RNG_SEED) -> np.ndarray:
    return points + np.random.default_rng(seed).normal(0.0, 3e-4, points.shape)


def box_on_box() -> tuple[np.ndarray, np.ndarray]:
    """A 10 × 10 × 8 cm box on a 30 × 30 × 5 cm one: points and (big 1, small 2) labels."""
    big = visible_box((0.0, 0.0, 0.0), (0.3, 0.3, 0.05))
    under = np.all(np.abs(big[:, :2] - 0.15) < 0.05, axis=1) & (big[:, 2] > 0.049)
    big = big[~under]
    small = visible_box((0.1, 0.1, 0.05), (0.1, 0.1, 0.08))
    pts = jitter(np.concatenate([big, small]))
    return pts, np.concatenate([np.full(len(big), 1), np.full(len(small), 2)])


def grey(n: int) -> np.ndarray:
    return np.full((n, 3), 0.5, dtype=np.float32)


def test_a_box_on_a_box_in_one_segment_has_a_valley_and_two_convex_parts() -> None:
    pts, two = box_on_box()
    merged = crease_features(pts, grey(len(pts)), np.ones(len(pts), np.int64), VIEW)[1]
    alone = jitter(visible_box((0.0, 0.0, 0.0), (0.3, 0.3, 0.05)))
    single = crease_features(alone, grey(len(alone)), np.ones(len(alone)), VIEW)[1]
    assert merged[VALLEY] > 0.01 and single[VALLEY] == 0.0
    assert merged[CONVEX] < 0.9 and single[CONVEX] > 0.99
    # segmented right, each box meets the other in a valley more than smoothly
    apart = crease_features(pts, grey(len(pts)), two, VIEW)
    assert apart[1][CONVEX] > 0.95 and apart[2][CONVEX] > 0.95
    for s in (1, 2):
        assert apart[s][VSEAM] > 0.2 and apart[s][VSEAM] > 2 * apart[s][SMOOTH]


def test_a_plate_cut_in_two_continues_smoothly_across_its_seam() -> None:
    plate = jitter(face((0.0, 0.0, 0.02), (0.2, 0.0, 0.0), (0.0, 0.1, 0.0)))
    halves = np.where(plate[:, 0] < 0.1, 1, 2)
    out = crease_features(plate, grey(len(plate)), halves, VIEW)
    for s in (1, 2):
        assert out[s][SMOOTH] > 0.2 and out[s][VSEAM] == 0.0
    # the same cut where the colour changes beyond a print's is not a smooth continuation
    colours = np.where((halves == 1)[:, None], [0.9, 0.1, 0.1], [0.1, 0.2, 0.9]).astype(np.float32)
    coloured = crease_features(plate, colours, halves, VIEW)
    assert coloured[1][SMOOTH] == 0.0


def test_a_segment_without_neighbours_has_no_seam_and_background_is_left_out() -> None:
    a = jitter(visible_box((0.0, 0.0, 0.0), (0.05, 0.05, 0.05)))
    b = jitter(visible_box((0.3, 0.0, 0.0), (0.05, 0.05, 0.05)), seed=4)
    labels = np.concatenate([np.full(len(a), 1), np.full(len(b), 0)])
    out = crease_features(np.concatenate([a, b]), grey(len(labels)), labels, VIEW)
    assert set(out) == {1}
    assert out[1][SMOOTH] == 0.0 and out[1][VSEAM] == 0.0
    assert np.all((out[1] >= 0.0) & (out[1] <= 1.0))
    assert crease_features(np.zeros((0, 3)), grey(0), np.zeros(0, int), VIEW) == {}
    lone = crease_features(np.zeros((1, 3)), grey(1), np.ones(1, int), VIEW)
    np.testing.assert_array_equal(lone[1], [0.0, 1.0, 0.0, 0.0])


def test_crease_features_do_not_depend_on_the_world_frame() -> None:
    pts, two = box_on_box()
    T = np.eye(4)
    T[:3, 3] = VIEW
    cloud = SceneCloud(pts, grey(len(pts)), np.arange(len(pts)), (1, len(pts)), T_world_cam=T)
    rot = Rotation.from_euler("xyz", [-110.0, 20.0, 35.0], degrees=True).as_matrix()
    shift = np.array([0.3, -0.2, 0.9])
    T1 = np.eye(4)
    T1[:3, :3] = rot
    T1[:3, 3] = rot @ VIEW + shift
    moved = SceneCloud(
        pts @ rot.T + shift,
        cloud.colors,
        cloud.pixel_index,
        cloud.image_shape,
        plane=np.array([*(rot @ cloud.plane[:3]), -(rot @ cloud.plane[:3]) @ shift]),
        T_world_cam=T1,
    )

    @dataclass
    class Seg:
        cloud: SceneCloud
        labels: np.ndarray

    _, X0 = all_segment_features(Seg(cloud, two.astype(np.int32)))
    _, X1 = all_segment_features(Seg(moved, two.astype(np.int32)))
    at = FEATURE_NAMES.index(CREASE_FEATURES[0])
    np.testing.assert_allclose(X1[:, at:], X0[:, at:], atol=1e-9)
    assert X0[1, at + VSEAM] > 0.2  # the small box's valley seam is seen in the table frame


def test_given_normals_are_the_ones_used() -> None:
    """The caller's normals replace the estimate: the same estimate gives the same row, normals
    that all point up see no crease in a box on a box."""
    from perception.convexity import ConvexityConfig, point_normals

    pts, _ = box_on_box()
    one = np.ones(len(pts), dtype=np.int64)
    estimated = crease_features(pts, grey(len(pts)), one, VIEW)[1]
    nrm = point_normals(pts, VIEW, ConvexityConfig().normal_radius_m)
    np.testing.assert_array_equal(
        crease_features(pts, grey(len(pts)), one, VIEW, normals=nrm)[1], estimated
    )
    up = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    flat = crease_features(pts, grey(len(pts)), one, VIEW, normals=up)[1]
    assert estimated[VALLEY] > 0.01 and flat[VALLEY] == 0.0


def test_the_segmenters_normals_are_kept_on_the_cloud_for_the_features() -> None:
    """``segment_cloud`` leaves its normal estimate on the cloud (in the cloud's order) and the
    features read it: the same features as a cloud that estimates them again."""
    import dataclasses

    import seg_scenes as sc

    from perception.cloud import frame_to_cloud
    from perception.convexity import ConvexityConfig, cloud_normals, point_normals
    from perception.segment import segment_cloud

    frame = sc.two_touching_boxes()
    cloud = frame_to_cloud(frame)
    seg = segment_cloud(cloud, rgb=frame.rgb)
    radius = ConvexityConfig().normal_radius_m
    kept = cloud.normals_cache[radius][1]
    assert cloud_normals(cloud, radius) is kept
    moved = dataclasses.replace(cloud, points_world=cloud.points_world + 0.1)
    assert cloud_normals(moved, radius) is not kept  # other points: estimated again
    fresh = point_normals(cloud.points_world, cloud.camera_world, radius)
    assert np.mean(np.einsum("ij,ij->i", kept, fresh) > 0.999) > 0.99
    ids, X = all_segment_features(seg)
    again = dataclasses.replace(seg, cloud=dataclasses.replace(cloud, normals_cache={}))
    ids2, X2 = all_segment_features(again)
    assert ids == ids2
    np.testing.assert_allclose(X, X2, atol=1e-9)
