"""Data shared by the perception algorithms (pure: numpy in, numpy out).

Frames: ``points_world`` are in the frame of the input (``T_world_cam`` of the frame applied).
For the twin that frame has z up; bare recordings (mOSD, OCID) have ``T_world_cam`` = identity,
so their "world" is the camera frame (y down). Nothing downstream assumes z is up: "up" is
always the unit normal of the RANSAC table plane, ``SceneCloud.plane[:3]``, and
:meth:`SceneCloud.table_axes` gives a right-handed table frame (x to the camera's right,
y away from the camera, z up) built from that normal and the camera pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The colour names a segment can have, in the dialog's vocabulary.
COLOR_NAMES: tuple[str, ...] = (
    "red",
    "orange",
    "yellow",
    "green",
    "blue",
    "purple",
    "pink",
    "brown",
    "white",
    "grey",
    "black",
)

#: The place words a segment can have (several at once, e.g. ``["leftmost", "front"]``).
PLACE_NAMES: tuple[str, ...] = ("leftmost", "rightmost", "front", "back", "middle", "on top")


@dataclass
class SceneCloud:
    """The coloured above-table point cloud of one frame.

    Attributes:
        points_world: (N, 3) float64 positions, metres, world frame (z up from the table
            when the frame's ``T_world_cam`` is known; camera frame for bare recordings).
        colors: (N, 3) float32 RGB in 0…1.
        pixel_index: (N,) int64 flat index ``row * W + col`` of each point's pixel.
        image_shape: (H, W) of the source frame.
        plane: (4,) float64 supporting plane ``a x + b y + c z + d = 0``, unit normal
            pointing up (towards the camera side), world frame.
        gt_labels: optional (N,) int32 ground-truth label per point, in the frame's own
            coding (``frame.labels`` as recorded, e.g. raw mOSD or OCID labels; the majority
            over the pixels a voxel point stands for).
        T_world_cam: (4, 4) float64 pose of the camera that saw the points.
        pixel_members: optional (M,) int64 flat pixel indices of every above-table pixel
            (before voxel downsampling) and ``pixel_owner`` (M,) int64 the index of the
            cloud point that represents it, so labels can be written densely on the grid.
        background_colors: optional (M, 3) float32 RGB 0…1 of a sample of the table
            plane's points next to the objects: the colour of the background label.
        normals_cache: by the radius of their estimate in metres, ``(points_world, normals)``:
            the (N, 3) float64 unit normals of that very points array, world frame
            (:func:`perception.convexity.cloud_normals`): the segmenter's estimate, reused by
            the ranker's features; a cloud with other points (``dataclasses.replace``,
            :meth:`subset`) estimates them again.
    """

    points_world: np.ndarray
    colors: np.ndarray
    pixel_index: np.ndarray
    image_shape: tuple[int, int]
    plane: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))
    gt_labels: np.ndarray | None = None
    T_world_cam: np.ndarray = field(default_factory=lambda: np.eye(4))
    pixel_members: np.ndarray | None = None
    pixel_owner: np.ndarray | None = None
    background_colors: np.ndarray | None = None
    normals_cache: dict[float, tuple[np.ndarray, np.ndarray]] = field(
        default_factory=dict, repr=False, compare=False
    )

    def __len__(self) -> int:
        return int(self.points_world.shape[0])

    def height_above_plane(self) -> np.ndarray:
        """(N,) float64 signed distance of every point to the plane, metres."""
        n = self.plane[:3]
        return np.asarray(self.points_world @ n + self.plane[3], dtype=np.float64)

    @property
    def camera_world(self) -> np.ndarray:
        """(3,) float64 camera centre, world frame."""
        return np.asarray(self.T_world_cam[:3, 3], dtype=np.float64)

    def view_dir_world(self) -> np.ndarray:
        """(3,) float64 unit viewing direction (camera optical axis, into the scene), world."""
        v = np.asarray(self.T_world_cam[:3, 2], dtype=np.float64)
        return v / max(float(np.linalg.norm(v)), 1e-12)

    def table_axes(self) -> np.ndarray:
        """(3, 3) float64 rotation whose rows are the table frame's axes in world coordinates.

        Row 0 (x): the camera's right, projected onto the table; row 1 (y): away from the
        camera along the table; row 2 (z): the plane normal (up). ``p_table = R @ p_world``.
        """
        up = np.asarray(self.plane[:3], dtype=np.float64)
        up = up / max(float(np.linalg.norm(up)), 1e-12)
        fwd = self.view_dir_world()
        fwd = fwd - (fwd @ up) * up
        if float(np.linalg.norm(fwd)) < 1e-6:  # looking straight down: use the image's up
            fwd = -np.asarray(self.T_world_cam[:3, 1], dtype=np.float64)
            fwd = fwd - (fwd @ up) * up
        fwd = fwd / max(float(np.linalg.norm(fwd)), 1e-12)
        right = np.cross(fwd, up)
        return np.stack([right, fwd, up])

    def label_image(self, labels: np.ndarray) -> np.ndarray:
        """Write (N,) per-point labels onto the (H, W) input grid (uint16; 0 elsewhere).

        When the cloud keeps ``pixel_members``/``pixel_owner`` every above-table pixel gets
        the label of the voxel point that represents it; otherwise only each point's own
        pixel is written.
        """
        h, w = self.image_shape
        out = np.zeros(h * w, dtype=np.uint16)
        lab = np.asarray(labels).astype(np.uint16)
        if self.pixel_members is not None and self.pixel_owner is not None and len(lab):
            out[self.pixel_members] = lab[self.pixel_owner]
        else:
            out[self.pixel_index] = lab
        return out.reshape(h, w)

    def subset(self, mask: np.ndarray) -> SceneCloud:
        """The cloud restricted to the points where ``mask`` (N,) bool is true."""
        idx = np.flatnonzero(mask)
        remap = np.full(len(self), -1, dtype=np.int64)
        remap[idx] = np.arange(len(idx))
        members = owner = None
        if self.pixel_members is not None and self.pixel_owner is not None:
            new_owner = remap[self.pixel_owner]
            keep = new_owner >= 0
            members, owner = self.pixel_members[keep], new_owner[keep]
        return SceneCloud(
            points_world=self.points_world[idx],
            colors=self.colors[idx],
            pixel_index=self.pixel_index[idx],
            image_shape=self.image_shape,
            plane=self.plane.copy(),
            gt_labels=None if self.gt_labels is None else self.gt_labels[idx],
            T_world_cam=self.T_world_cam.copy(),
            pixel_members=members,
            pixel_owner=owner,
            background_colors=self.background_colors,
        )


@dataclass
class SegmentAttributes:
    """What the dialog can say about one segment.

    Attributes:
        id: the segment's label (1…n) in :attr:`Segmentation.labels`.
        color: dominant colour name, one of :data:`COLOR_NAMES`.
        centroid_world: (3,) float64 mean position, metres, world frame.
        box_center: (3,) float64 centre of the oriented bounding box, world frame.
        box_R: (3, 3) float64 rotation whose columns are the box axes in world coordinates
            (column 2 is the table normal: boxes stand upright on the table).
        box_extent: (3,) float64 full side lengths along the columns of ``box_R``, metres.
        volume_m3: box volume, cubic metres.
        place: words of :data:`PLACE_NAMES` that fit the segment, seen from the camera.
        n_points: number of cloud points in the segment.
    """

    id: int
    color: str
    centroid_world: np.ndarray
    box_center: np.ndarray
    box_R: np.ndarray
    box_extent: np.ndarray
    volume_m3: float
    place: list[str]
    n_points: int


@dataclass
class Segmentation:
    """A labelling of a :class:`SceneCloud` into object hypotheses.

    Attributes:
        cloud: the above-table cloud that was segmented.
        labels: (N,) int32, 0 = background, 1…n = segments (ids are contiguous).
        segments: attributes of segments 1…n, in id order.
        view_dir_world: (3,) float64 unit vector from the camera into the scene, world frame.
    """

    cloud: SceneCloud
    labels: np.ndarray
    segments: list[SegmentAttributes]
    view_dir_world: np.ndarray

    @property
    def n_segments(self) -> int:
        """The number of segments (background excluded)."""
        return len(self.segments)

    def segment(self, segment_id: int) -> SegmentAttributes:
        """The attributes of segment ``segment_id`` (1…n); ``KeyError`` if there is none."""
        for s in self.segments:
            if s.id == segment_id:
                return s
        raise KeyError(f"no segment {segment_id}; ids are 1…{len(self.segments)}")

    def mask(self, segment_id: int) -> np.ndarray:
        """(N,) bool: the points of segment ``segment_id``."""
        return np.asarray(self.labels == segment_id)

    def label_image(self) -> np.ndarray:
        """(H, W) uint16 labels on the input grid: 0 = not an object, 1…n = segments."""
        return self.cloud.label_image(self.labels)
