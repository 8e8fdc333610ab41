from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from bus.errors import InputError
from hw.pcd import read_pcd, write_pcd
from hw.replay import Intrinsics, ReplayHead, list_frames, load_frame


def _organized_fields(h: int = 6, w: int = 8) -> dict[str, np.ndarray]:
    fx = fy = 10.0
    cx, cy = (w - 1) / 2, (h - 1) / 2
    v, u = np.mgrid[0:h, 0:w]
    z = np.full((h, w), 1.5, np.float32)
    z[0, 0] = np.nan
    x = ((u - cx) * z / fx).astype(np.float32)
    y = ((v - cy) * z / fy).astype(np.float32)
    rgba = ((255 << 24) | (10 << 16) | (20 << 8) | 30) * np.ones(h * w, np.uint32)
    label = (np.arange(h * w) % 3 * 10).astype(np.uint32)
    return {"label": label, "x": x.ravel(), "y": y.ravel(), "z": z.ravel(), "rgba": rgba}


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_compressed"])
def test_pcd_round_trip_keeps_every_field(tmp_path: Path, kind: str) -> None:
    fields = _organized_fields()
    path = tmp_path / f"c_{kind}.pcd"
    write_pcd(path, fields, width=8, height=6, data=kind)
    cloud = read_pcd(path)
    assert cloud.organized and cloud.width == 8 and cloud.height == 6
    assert set(cloud.fields) == {"label", "x", "y", "z", "rgba"}
    np.testing.assert_array_equal(cloud.fields["label"], fields["label"])
    np.testing.assert_allclose(cloud.fields["x"], fields["x"], rtol=1e-6)
    assert cloud.rgb()[5].tolist() == [10, 20, 30]


def test_organized_pcd_to_frame_recovers_intrinsics(tmp_path: Path) -> None:
    write_pcd(tmp_path / "a.pcd", _organized_fields(), width=8, height=6)
    frame = load_frame(tmp_path / "a.pcd")
    np.testing.assert_allclose(frame.K, [[10, 0, 3.5], [0, 10, 2.5], [0, 0, 1]], atol=1e-4)
    assert frame.depth[0, 0] == 0.0 and frame.depth[1, 1] == pytest.approx(1.5)
    assert frame.labels is not None and frame.labels.ravel()[2] == 20
    assert frame.rgb[1, 1].tolist() == [10, 20, 30]


def test_unorganized_pcd_is_projected(tmp_path: Path) -> None:
    f = _organized_fields()
    keep = np.isfinite(f["z"])
    fields = {k: v[keep] for k, v in f.items()}
    write_pcd(tmp_path / "u.pcd", fields, data="binary")
    frame = load_frame(tmp_path / "u.pcd", Intrinsics(10, 10, 3.5, 2.5))
    assert frame.shape == (480, 640)
    assert (frame.depth > 0).sum() == keep.sum()


@pytest.mark.parametrize(
    "content, problem",
    [
        (b"VERSION 0.7\nFIELDS x y z\n", "DATA"),
        (b"FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 2\nHEIGHT 1\nDATA binary\n\x00", "bytes"),
        (b"FIELDS x\nSIZE 3\nTYPE F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1\n", "unsupported"),
        (
            b"FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nHEIGHT 1\nDATA binary_compressed\n"
            b"\x10\x00\x00\x00\x04\x00\x00\x00abc",
            "truncated",
        ),
    ],
)
def test_broken_pcd_names_file_and_problem(tmp_path: Path, content: bytes, problem: str) -> None:
    path = tmp_path / "broken.pcd"
    path.write_bytes(content)
    with pytest.raises(InputError, match=problem) as info:
        read_pcd(path)
    assert "broken.pcd" in str(info.value)


def _rgbd_folder(root: Path, with_intrinsics: bool) -> Path:
    for sub in ("rgb", "depth", "label"):
        (root / sub).mkdir(parents=True)
    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[..., 0] = 255  # red in RGB
    cv2.imwrite(str(root / "rgb" / "f0.png"), rgb[..., ::-1])
    cv2.imwrite(str(root / "depth" / "f0.png"), np.full((4, 5), 1234, np.uint16))
    cv2.imwrite(str(root / "label" / "f0.png"), np.full((4, 5), 3, np.uint16))
    if with_intrinsics:
        (root / "intrinsics.json").write_text(json.dumps({"fx": 5, "fy": 5, "cx": 2, "cy": 1.5}))
    return root


def test_rgbd_folder(tmp_path: Path) -> None:
    root = _rgbd_folder(tmp_path / "seq", True)
    assert len(list_frames(root)) == 1
    frame = load_frame(root)
    assert frame.rgb[0, 0].tolist() == [255, 0, 0]
    assert frame.depth[0, 0] == pytest.approx(1.234)
    assert frame.K[0, 0] == 5 and frame.labels is not None and frame.labels[0, 0] == 3


def test_rgbd_without_intrinsics_asks_for_them(tmp_path: Path) -> None:
    root = _rgbd_folder(tmp_path / "seq", False)
    with pytest.raises(InputError, match="intrinsics"):
        load_frame(root / "rgb" / "f0.png")
    assert load_frame(root / "rgb" / "f0.png", Intrinsics.parse("5,5,2,1.5")).K[0, 2] == 2


def test_rgbd_principal_point_outside_the_image_is_refused(tmp_path: Path) -> None:
    root = _rgbd_folder(tmp_path / "seq", False)
    for text in ("5,5,5,1.5", "5,5,2,4", "5,5,500,1.5"):  # the image is 5 wide, 4 high
        with pytest.raises(InputError, match=r"f0\.png: the principal point .* outside the 5×4"):
            load_frame(root / "rgb" / "f0.png", Intrinsics.parse(text))
    assert load_frame(root / "rgb" / "f0.png", Intrinsics.parse("5,5,4.9,3.9")).K[1, 2] == 3.9


def test_organized_pcd_keeps_its_own_intrinsics(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    write_pcd(tmp_path / "a.pcd", _organized_fields(), width=8, height=6)
    frame = load_frame(tmp_path / "a.pcd", Intrinsics.parse("100,100,10,10"))
    np.testing.assert_allclose(frame.K, [[10, 0, 3.5], [0, 10, 2.5], [0, 0, 1]], atol=1e-4)
    assert "are not used" in caplog.text
    caplog.clear()
    load_frame(tmp_path / "a.pcd", Intrinsics.parse("10,10,3.5,2.5"))
    assert "are not used" not in caplog.text


def test_replay_head_loops(tmp_path: Path) -> None:
    write_pcd(tmp_path / "a.pcd", _organized_fields(), width=8, height=6)
    write_pcd(tmp_path / "b.pcd", _organized_fields(), width=8, height=6)
    head = ReplayHead([tmp_path])
    ids = [Path(head.capture().frame_id).name for _ in range(3)]
    assert ids == ["a.pcd", "b.pcd", "a.pcd"]


def test_shared_data(data_root: Path) -> None:
    mosd = data_root / "mosd-learn"
    frames = list_frames(mosd)
    assert len(frames) == 45 and frames[1].endswith("learn1.pcd")
    frame = load_frame(frames[0])
    np.testing.assert_allclose(np.diag(frame.K)[:2], [525.0, 525.0], atol=1e-3)
    assert frame.labels is not None and (frame.labels // 10 >= 2).any()
    ocid = sorted((data_root / "ocid-easy" / "rgb").glob("*.png"))
    frame = load_frame(ocid[0], Intrinsics(615, 615, 320, 240))
    assert frame.labels is not None and frame.depth.max() > 0.3
