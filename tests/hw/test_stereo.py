"""The OpenCV stereo head on rendered recordings, read through ``cv2.VideoCapture``."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest

from bus.errors import ConfigError, DeviceError
from bus.messages import RgbdFrame
from hw.calibration import StereoCalibration, load_stereo_calibration, save_stereo_calibration
from hw.interfaces import Head
from hw.stereo import (
    Rectifier,
    StereoConfig,
    StereoHead,
    VideoCaptureSource,
    open_stereo_head,
)
from hw.stereo_synthetic import SyntheticRecording, write_synthetic_recording

CFG = StereoConfig(num_disparities=96, read_timeout_s=10.0)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> SyntheticRecording:
    return write_synthetic_recording(tmp_path_factory.mktemp("stereo"), n_frames=2)


def _check_depth(frame: RgbdFrame, truth_m: np.ndarray) -> None:
    h, w = truth_m.shape
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (h, w)
    valid = frame.depth > 0
    # Everything right of the search range must match (the left band has no partner).
    assert valid[:, CFG.num_disparities + 8 :].mean() > 0.9
    rel = np.abs(frame.depth[valid] - truth_m[valid]) / truth_m[valid]
    assert np.mean(rel < 0.03) > 0.95
    box = frame.depth[h // 4 + 5 : h * 3 // 4 - 5, w * 3 // 8 + 5 : w * 5 // 8 - 5]
    bg = frame.depth[5 : h // 4 - 5, CFG.num_disparities + 8 : w - 5]
    np.testing.assert_allclose(np.median(box[box > 0]), truth_m[h // 2, w // 2], rtol=0.02)
    np.testing.assert_allclose(np.median(bg[bg > 0]), truth_m[5, w - 5], rtol=0.02)


def test_two_image_sequences_give_depth_of_the_scene(recording: SyntheticRecording) -> None:
    with open_stereo_head(
        recording.calibration_path, recording.left_pattern, recording.right_pattern, config=CFG
    ) as head:
        assert isinstance(head, Head)
        frame = head.capture()
        _check_depth(frame, recording.depth_m)
        assert frame.rgb.shape == (*recording.depth_m.shape, 3)
        np.testing.assert_allclose(frame.K[0, 0], 300.0, rtol=1e-6)
        np.testing.assert_allclose(frame.T_world_cam, np.eye(4), atol=1e-9)
        # RGB order: the rectified left image equals the left file, channels reversed.
        left_bgr = _imread(recording.left_pattern % 0)
        np.testing.assert_array_equal(frame.rgb[10:-10, 10:-10], left_bgr[10:-10, 10:-10, ::-1])


def test_side_by_side_stream_matches_two_streams(recording: SyntheticRecording) -> None:
    with open_stereo_head(
        recording.calibration_path, recording.side_by_side_pattern, side_by_side=True, config=CFG
    ) as head:
        frame = head.capture()
    _check_depth(frame, recording.depth_m)


@pytest.mark.slow
def test_side_by_side_video_file(recording: SyntheticRecording, tmp_path: Path) -> None:
    left, right = _imread(recording.left_pattern % 0), _imread(recording.right_pattern % 0)
    h, w = left.shape[:2]
    path = tmp_path / "sbs.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"FFV1"), 10.0, (2 * w, h))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write FFV1 video")
    for _ in range(3):
        writer.write(np.hstack([left, right]))
    writer.release()
    with open_stereo_head(
        recording.calibration_path, str(path), side_by_side=True, config=CFG
    ) as head:
        frames = [head.capture() for _ in range(3)]
        with pytest.raises(DeviceError, match="no frame"):
            head.capture()
    for frame in frames:
        _check_depth(frame, recording.depth_m)


@pytest.mark.slow
def test_recording_ends_with_device_error_or_loops(recording: SyntheticRecording) -> None:
    with open_stereo_head(
        recording.calibration_path, recording.left_pattern, recording.right_pattern, config=CFG
    ) as head:
        for _ in range(recording.n_frames):
            head.capture()
        with pytest.raises(DeviceError, match="no frame"):
            head.capture()
    looping = StereoConfig(num_disparities=96, loop=True)
    with open_stereo_head(
        recording.calibration_path, recording.left_pattern, recording.right_pattern, config=looping
    ) as head:
        for _ in range(recording.n_frames + 1):
            assert head.capture().depth.max() > 0


def _imread(path: str) -> np.ndarray:
    img = cv2.imread(path)
    assert img is not None, path
    return img


def _unrectify(
    img: np.ndarray, K: np.ndarray, D: np.ndarray, rect: np.ndarray, P: np.ndarray
) -> np.ndarray:
    """The raw (distorted, unrotated) view whose rectification is ``img``."""
    h, w = img.shape[:2]
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    in_rect = cv2.undistortPoints(pts, K, D, R=rect, P=P).reshape(h, w, 2).astype(np.float32)
    return cv2.remap(
        img, in_rect[..., 0], in_rect[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def test_distorted_rotated_rig_is_rectified_before_matching(tmp_path: Path) -> None:
    w, h = 320, 240
    calib = StereoCalibration(
        K1=np.array([[310.0, 0.0, 162.0], [0.0, 306.0, 118.0], [0.0, 0.0, 1.0]]),
        D1=np.array([-0.06, 0.01, 0.001, -0.001, 0.0]),
        K2=np.array([[302.0, 0.0, 157.0], [0.0, 300.0, 121.0], [0.0, 0.0, 1.0]]),
        D2=np.array([0.04, -0.005, 0.0, 0.0, 0.0]),
        R=cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0],
        T=np.array([-0.12, 0.002, 0.001]),
        image_size=(w, h),
        T_world_cam=np.array(
            [[1.0, 0.0, 0.0, 0.1], [0.0, 0.0, 1.0, -0.5], [0.0, -1.0, 0.0, 1.2], [0, 0, 0, 1.0]]
        ),
    )
    rect = Rectifier(calib)
    ideal = write_synthetic_recording(
        tmp_path / "ideal",
        size=(w, h),
        fx=float(rect.K[0, 0]),
        baseline_m=rect.baseline_m,
        n_frames=1,
    )
    raw = tmp_path / "raw"
    raw.mkdir()
    left_rect = _imread(ideal.left_pattern % 0)
    right_rect = _imread(ideal.right_pattern % 0)
    cv2.imwrite(
        str(raw / "l_0000.png"), _unrectify(left_rect, calib.K1, calib.D1, rect.R1, rect.P1)
    )
    cv2.imwrite(
        str(raw / "r_0000.png"), _unrectify(right_rect, calib.K2, calib.D2, rect.R2, rect.P2)
    )
    save_stereo_calibration(tmp_path / "rig.xml", calib)

    with open_stereo_head(
        tmp_path / "rig.xml", str(raw / "l_%04d.png"), str(raw / "r_%04d.png"), config=CFG
    ) as head:
        frame = head.capture()
    valid = frame.depth > 0
    rel = np.abs(frame.depth[valid] - ideal.depth_m[valid]) / ideal.depth_m[valid]
    assert valid[:, CFG.num_disparities + 8 :].mean() > 0.8
    assert np.mean(rel < 0.03) > 0.9
    # The rectified left camera is the raw left camera turned by R1: T_world_cam follows.
    np.testing.assert_allclose(
        frame.T_world_cam[:3, :3], calib.T_world_cam[:3, :3] @ rect.R1.T, atol=1e-9
    )
    np.testing.assert_allclose(frame.T_world_cam[:3, 3], calib.T_world_cam[:3, 3])


def _calib() -> StereoCalibration:
    K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    return StereoCalibration(
        K1=K,
        D1=np.zeros(5),
        K2=K.copy(),
        D2=np.zeros(5),
        R=np.eye(3),
        T=np.array([-0.1, 0.0, 0.0]),
        image_size=(640, 480),
    )


@pytest.mark.parametrize("suffix", [".yaml", ".xml"])
def test_calibration_round_trip(tmp_path: Path, suffix: str) -> None:
    calib = _calib()
    path = tmp_path / f"c{suffix}"
    save_stereo_calibration(path, calib)
    back = load_stereo_calibration(path)
    for name in ("K1", "D1", "K2", "D2", "R", "T", "T_world_cam"):
        np.testing.assert_array_equal(getattr(back, name), getattr(calib, name))
    assert back.image_size == (640, 480) and back.source == str(path)


def test_opencv_sample_names_are_accepted(tmp_path: Path) -> None:
    path = tmp_path / "sample.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    c = _calib()
    for name, value in (
        ("M1", c.K1),
        ("D1", c.D1[None]),
        ("M2", c.K2),
        ("D2", c.D2[None]),
        ("R", c.R),
        ("T", c.T[:, None]),
    ):
        fs.write(name, value)
    fs.write("image_size", np.array([[640, 480]], dtype=np.int32))
    fs.release()
    back = load_stereo_calibration(path)
    assert back.image_size == (640, 480)
    np.testing.assert_array_equal(back.K2, c.K2)


def _write_yaml(path: Path, drop: str = "", **override: np.ndarray) -> Path:
    c = _calib()
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    values = {
        "K1": c.K1,
        "D1": c.D1[None],
        "K2": c.K2,
        "D2": c.D2[None],
        "R": c.R,
        "T": c.T[:, None],
    }
    values.update(override)
    for name, value in values.items():
        if name != drop:
            fs.write(name, value)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    return path


@pytest.mark.parametrize(
    ("drop", "override", "match"),
    [
        ("K2", {}, "missing node K2"),
        ("", {"R": np.eye(4)}, r"R must have shape \(3, 3\)"),
        ("", {"T": np.array([[-100.0], [0.0], [0.0]])}, "millimetres"),
        ("", {"T": np.array([[0.1], [0.0], [0.0]])}, "left and right swapped"),
        ("", {"R": np.diag([1.0, 1.0, -1.0])}, "not a rotation"),
        ("", {"D1": np.zeros((1, 3))}, "D1 must hold"),
        ("", {"K1": np.zeros((3, 3))}, "K1 is not a camera matrix"),
    ],
)
def test_wrong_calibration_names_file_and_problem(
    tmp_path: Path, drop: str, override: dict[str, np.ndarray], match: str
) -> None:
    path = _write_yaml(tmp_path / "bad.yaml", drop, **override)
    with pytest.raises(ConfigError, match=match) as info:
        calib = load_stereo_calibration(path)
        Rectifier(calib)
    assert str(path) in str(info.value)


def test_missing_and_garbage_calibration_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_stereo_calibration(tmp_path / "nope.yaml")
    garbage = tmp_path / "garbage.yaml"
    garbage.write_text("this: [is not, {an opencv\n file")
    with pytest.raises(ConfigError, match=str(garbage)):
        load_stereo_calibration(garbage)


def test_calibration_for_another_image_size(recording: SyntheticRecording, tmp_path: Path) -> None:
    path = tmp_path / "vga.yaml"
    save_stereo_calibration(path, _calib())
    with (
        open_stereo_head(path, recording.left_pattern, recording.right_pattern, config=CFG) as head,
        pytest.raises(ConfigError, match="640x480 images, the left image is 320x240"),
    ):
        head.capture()


def test_missing_devices_are_named(tmp_path: Path, recording: SyntheticRecording) -> None:
    with pytest.raises(DeviceError, match=r"nope\.avi: no such file"):
        open_stereo_head(
            recording.calibration_path, str(tmp_path / "nope.avi"), recording.right_pattern
        )
    with pytest.raises(DeviceError, match="cannot open stream"):
        open_stereo_head(
            recording.calibration_path, str(tmp_path / "none_%04d.png"), recording.right_pattern
        )
    with pytest.raises(ConfigError, match="right stream is missing"):
        VideoCaptureSource("0")


class _StuckSource:
    """A device that never returns from a read (or, with ``stuck_open``, from opening)."""

    name = "stuck-cam"

    def __init__(self, stuck_open: bool = False) -> None:
        self.release = threading.Event()
        self.stuck_open = stuck_open
        self.opens = 0

    def open(self) -> None:
        self.opens += 1
        if self.stuck_open:
            self.release.wait()

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        self.release.wait()
        raise DeviceError("released")

    def close(self) -> None:
        self.release.set()


def test_a_device_that_stops_answering_raises_instead_of_hanging(
    recording: SyntheticRecording,
) -> None:
    calib = load_stereo_calibration(recording.calibration_path)
    source = _StuckSource()
    head = StereoHead(calib, source, StereoConfig(read_timeout_s=0.2))
    try:
        with pytest.raises(DeviceError, match=r"stuck-cam: no answer within 0\.2 s"):
            head.capture()
        # Once stuck, the head refuses further reads straight away...
        with pytest.raises(DeviceError, match="stopped answering; close and reopen"):
            head.capture()
        # ...until closed and reopened, which tries the device afresh.
        head.close()
        with pytest.raises(DeviceError, match="no answer within"):
            head.capture()
        assert source.opens == 2
    finally:
        source.release.set()
        head.close()
    stuck_open = _StuckSource(stuck_open=True)
    try:
        with pytest.raises(DeviceError, match="no answer within"):
            StereoHead(calib, stuck_open, StereoConfig(read_timeout_s=0.2)).open()
    finally:
        stuck_open.release.set()


@pytest.mark.sim
@pytest.mark.slow
def test_twin_stereo_pair_through_the_device_path(tmp_path: Path) -> None:
    """The twin's stereo renderer, recorded as image files and read back like a camera.

    The twin's surfaces are flat colours, so SGBM only matches near edges; the texture filter
    must keep it from inventing depth elsewhere, and what it keeps must be right — a
    cross-check of the baseline sign, intrinsics and pose conventions against the renderer.
    """
    twin_mod = pytest.importorskip("sim.twin")
    from sim.scene_file import load_scene

    scene = Path(__file__).resolve().parents[2] / "sim" / "scenes" / "default.yaml"
    with twin_mod.Twin(load_scene(scene)) as twin:
        pair = twin.head.capture_stereo()
    h, w = pair.left_rgb.shape[:2]
    cv2.imwrite(str(tmp_path / "l_0000.png"), pair.left_rgb[..., ::-1])
    cv2.imwrite(str(tmp_path / "r_0000.png"), pair.right_rgb[..., ::-1])
    save_stereo_calibration(
        tmp_path / "twin.yaml",
        StereoCalibration(
            K1=pair.K,
            D1=np.zeros(5),
            K2=pair.K.copy(),
            D2=np.zeros(5),
            R=np.eye(3),
            T=np.array([-pair.baseline_m, 0.0, 0.0]),
            image_size=(w, h),
            T_world_cam=pair.T_world_left,
        ),
    )
    with open_stereo_head(
        tmp_path / "twin.yaml", str(tmp_path / "l_%04d.png"), str(tmp_path / "r_%04d.png")
    ) as head:
        frame = head.capture()
    np.testing.assert_allclose(frame.K, pair.K, atol=1e-9)
    np.testing.assert_allclose(frame.T_world_cam, pair.T_world_left, atol=1e-9)
    valid = (frame.depth > 0) & (pair.depth_true > 0)
    assert valid.sum() > 2000
    rel = np.abs(frame.depth[valid] - pair.depth_true[valid]) / pair.depth_true[valid]
    assert np.median(rel) < 0.03


@pytest.mark.hardware
def test_real_stereo_camera() -> None:
    """Needs INTERSEG_STEREO_CALIB and INTERSEG_STEREO_LEFT (and _RIGHT, or _SBS=1)."""
    calib = os.environ.get("INTERSEG_STEREO_CALIB")
    left = os.environ.get("INTERSEG_STEREO_LEFT")
    if not calib or not left:
        pytest.skip("set INTERSEG_STEREO_CALIB and INTERSEG_STEREO_LEFT")
    sbs = os.environ.get("INTERSEG_STEREO_SBS") == "1"
    right = None if sbs else os.environ.get("INTERSEG_STEREO_RIGHT")
    with open_stereo_head(calib, left, right, side_by_side=sbs) as head:
        frame = head.capture()
    assert (frame.depth > 0).mean() > 0.2
