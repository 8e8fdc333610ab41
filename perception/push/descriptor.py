"""Learning and recognising a segmented object (paper §IV-D, §V-D).

The descriptor is a receptive-field co-occurrence histogram (RFCH, Ekvall & Kragić): every
pixel gets a receptive-field vector — normalised colour, first derivative (gradient
magnitude) and second derivative (Laplacian) of the intensity — which is quantised against
cluster centres learned on the object; the histogram counts pairs of quantised pixels a few
pixels apart. Recognition scans windows of the object's size, keeps those whose histogram
intersection with the model is high — and, after them, windows on depth-continuous regions
of the object's colours (its chromaticity histogram back-projected), where the scan's windows
missed a partly hidden or turned object — and confirms a window by colour ICP of the learned
RGB-D points (accepted when the mean position + colour distance is below a threshold — the
paper's 1 cm; 5.5 mm on the twin's clean depth, 7 mm when few learned points lie in front of
the surface the camera saw — colour weighted as in relocalisation).

As measured in the twin (``bench/bench_recognition.py``) the paper's 1 cm test alone also
accepts a small unicoloured object fitted into part of a larger blob of its colour and
rejects a correct match whose learned points are partly hidden. So the distance is taken
over the learned points the camera can see after the motion (not those turned away or
behind an occluder), most of them must be inliers, and the depth-continuous surface of the
object's colours that the match lies on must fit the learned object's box.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits  # type: ignore[import-untyped, unused-ignore]

from bus.errors import InputError
from perception.push.cloud import OrganisedCloud, axis_depth, fit_support_plane, project
from perception.push.colour_icp import (
    ColourTree,
    IcpConfig,
    bhattacharyya,
    chroma_histogram,
    colour_icp,
    initial_poses,
    transform,
)
from perception.push.types import PushAnalysis

log = logging.getLogger(__name__)

#: Feature definition version; a model with another version is refused.
DESCRIPTOR_VERSION = 1


@dataclass(frozen=True)
class DescriptorConfig:
    """Parameters of the RFCH descriptor and of recognition.

    Attributes:
        n_clusters: receptive-field clusters (histogram is n × n, symmetric).
        offsets_px: pixel offsets whose pairs are counted.
        derivative_weight: scale of the derivative features relative to chroma.
        outlier_factor: pixels farther from every centre than this × the training radius are
            not counted.
        stride_fraction: window stride as a fraction of the window size.
        min_intersection: windows with a lower histogram intersection are not confirmed.
        max_candidates: at most this many windows are confirmed by ICP.
        accept_distance_m: ICP acceptance: mean position + colour distance of the visible
            learned points, metres. The paper's 1 cm suits stereo depth; on the twin's
            rendered depth true matches lie at 1–4 mm (a turned or textured object up to
            7 mm) and same-coloured objects of another shape at 6–9 mm.
        clear_distance_m: a match between ``accept_distance_m`` and this is accepted too
            when few of its visible points lie in front of the seen surface (at most
            ``clear_violations``): a wrong object fitted at that distance pokes out of the
            surface (violations 0.3–0.5 in the twin), a true match turned or textured
            rarely does (about 0.1).
        clear_violations: see ``clear_distance_m``.
        min_height_m: only points this far above the table take part in ICP, metres.
        icp_points: learned points used for ICP and the checks (subsampled).
        yaw_starts_rad: turns about the table normal ICP starts from in each window.
        depth_tolerance_m: a moved learned point this close (along the ray) to the surface
            the camera saw counts as seen; farther behind as hidden, in front as a
            violation, metres.
        min_visible: at least this share of the learned points must be seen (or violate).
        min_inliers: at least this share of the visible points must lie within the ICP
            inlier distance (position + colour).
        colour_tolerance: a pixel is of the object's colours within this normalised-RGB
            distance of a learned point.
        depth_jump_m: neighbouring pixels farther apart in depth belong to different
            surfaces, metres.
        box_margin_m: margin of the learned points' box for the size check, metres.
        max_outside: at most this share of the found surface may fall outside that box:
            rejects a match inside a larger blob of the same colour.
        box_learned_extent: … plus the share that fell outside it in the frame the object
            was learned from (``ObjectModel.outside_learned``), up to this much: a model
            learned from a mask holding part of the object (24-60 % in the held-out misses
            of seeds 223 and 234) has a box smaller than the object, whose own surface then
            falls outside it wherever it is found (0.21-0.32). Only for a fit with at most
            ``clear_violations`` whose lowest part lies within ``rest_tolerance_m`` of where
            the learned points' lay (``Check.lift_m``: resting on the table as the object
            did): a model of a quarter of a can fitted onto a similar-coloured object as
            well as onto the can (2.1 mm, violations 0.04, 0.35 outside), but 6 mm higher.
            0: off.
        box_colour_mass: the found surface is of the object's main colours: the most
            frequent (r, g) bins holding this share of the learned points (1: any learned
            point's colour). A model whose mask held a few pixels of a neighbour (or whose
            colours include a minor one) otherwise joins a touching neighbour of that colour
            to the match (seed 91: a can with 5 % of a red cube's pixels, fitted to 0.1 mm,
            had 31 % of its surface outside the box, all on the cube).
        box_learned_view: the found surface's points outside the box count only where the
            camera, when the object was learned, saw that place (off: everywhere): an object
            learned partly hidden behind another (or turned) is larger than its learned
            points, and what the box test finds beyond them lay out of sight then (seed 112:
            a cube learned behind a mug fits its true pose at 1.7 mm with 18 % of its
            surface outside the box). Not below the table it stood on (see
            ``box_hidden_to_table``): a fit turned over would hide a larger blob's extra part
            under the table. Measured on
            the eval-push dump replays (``bench_push_offline.py DIR --json EVAL
            --recognition``, similar/different/occluded/FP, off -> on): seeds 110-114
            0.897/0.923/0.897/0.053 -> 0.923/0.923/0.897/0.053, 100-104 0.816/0.737/0.711/
            0.105 -> 0.842/0.763/0.737/0.105, 70-74 0.842/0.816/0.816/0.135 -> 0.868/0.816/
            0.816/0.135; 120-124, 90-94 and 80-84 unchanged (six misses became finds, no find
            was lost, no false positive added); ground-truth masks (``bench_recognition.py
            --mask gt --seeds 0-9 --dset box_learned_view=true``) 0.946/0.950/0.950/0.000
            both ways.
        box_hidden_to_table: what was hidden when the object was learned counts down to the
            table under it (``LearnedView.table_z``) instead of down to the learned points'
            lowest point (off): an object learned with its foot behind a lower neighbour has
            learned points only from above the neighbour, and its foot, in view wherever it
            is found, lay below them (seed 242: a tall box learned behind a can fits its
            similar view at 1.7 mm with 7 % of its surface outside the box).
            Measured off -> on on the nine eval-push dump sets of seeds 190-274 (models
            learned once from the tracker's replay, Table I recognised with both; counts of
            similar/different/occluded/after-push-3 finds and false positives): 200-204
            29/29/31/34/3 -> 30/30/32/35/3 of 40 (seed 203 obj 3), 240-244 35/33/34/36/0 ->
            36/34/35/37/0 of 40 (seed 242 obj 1); 190-194, 210-234, 250-274 unchanged.
        colour_candidates: besides the descriptor's windows, this many windows centred on
            regions of the object's colours are confirmed (see :func:`colour_regions`).
        colour_first: the colour regions' windows are ranked with the descriptor's by histogram
            intersection (and suppress descriptor windows they overlap) instead of being tried
            after them. Measured on the cached bench_recognition frames: false positives with
            ground-truth masks 0.035 -> 0.028, but with the tracked masks two occluded objects
            fitted onto a same-coloured cube found first (occluded 0.644 -> 0.610).
        colour_bins: bins per axis of the (r, g) chromaticity histogram back-projected.
        colour_mass: the object's colours are the most frequent bins holding this share of
            its learned points (the rest: stray pixels of a mask off the object).
        region_min_share: a colour region must hold at least this share of the learned
            points' pixel count (a partly occluded object still does) …
        region_max_share: … and at most this multiple of it.
        region_min_similarity: and its chromaticity histogram must resemble the object's
            (Bhattacharyya coefficient) at least this much.
        visible_refinements: after each ICP run, this many times the learned points hidden
            at the pose found (turned away, or behind something) are left out and ICP run
            again on the rest from there (off: it admits false positives): their wrong
            pairs pull the fit of a turned or partly hidden object off (in the twin a tall
            box turned 45° with its foot behind a cube: 9 mm, half its visible points in
            front of the surface, even from the true pose, which fits within 2.2 mm).
            Measured 0 -> 2 on the eval-push dumps of e8653da (seeds 40, 50-54, 43 trials):
            similar view 0.860 -> 0.907, different 0.837 -> 0.860, occluded 0.721 -> 0.767,
            but false positives 0 -> 0.047 (a wooden block fitted, 60 % of it visible,
            across other objects); bench_recognition ground-truth masks, seeds 0-9, on the
            same frames: similar 0.921 -> 0.921, different 1.000 -> 1.000, occluded
            0.825 -> 0.850, false positives 0 -> 0.
        visible_icp: every ICP iteration pairs only the learned points the camera can see
            under the current motion (not those turned away or behind the seen surface; off:
            a trade). The check scores the visible points, and the hidden ones pull the fit
            off the true pose onto the visible surfaces: in the eval-push dumps of seeds
            90-104 five misses inspected all pass the check at the ground-truth pose (2-3 mm,
            violations <= 0.06) but ICP from there drifts to 6-12 mm, violations 0.3-0.6.
            Measured on (similar/different/occluded/FP): seeds 90-94 0.850/0.825/0.875/0.000
            -> 0.875/0.900/0.800/0.000, 100-104 0.816/0.737/0.711/0.105 -> 0.816/0.868/0.711/
            0.132, 70-74 0.842/0.816/0.816/0.135 -> 0.816/0.842/0.816/0.162: turned objects
            are found far more often, but fits that slide behind an occluder or into a
            same-coloured blob, hiding what does not fit, are accepted too.
        visible_retry_violations: a start whose fit (on every learned point) fails is fitted
            once more with ``visible_icp``, and that fit accepted when it passes and at most
            this share of its visible points lies in front of the seen surface (negative:
            off). A turned object's true pose has few (0.01-0.06 in the dumps). Measured
            0.1 vs off (similar/different/occluded/FP): seeds 90-94 0.850/0.825/0.875/0.000 ->
            0.875/0.900/0.875/0.000; 100-104 0.816/0.737/0.711/0.105 -> 0.816/0.868/0.711/
            0.132; 70-74 0.842/0.816/0.816/0.135 -> 0.842/0.842/0.816/0.135; 80-84
            0.975/0.900/0.900/0.026 -> 0.975/0.925/0.900/0.051; 50-54 0.838/0.811/0.730/0.000
            -> 0.892/0.811/0.784/0.027: every recognition rate up or equal, but three more
            false positives (two of them with under half the learned points visible). Off
            until ``visible_retry_rest_m`` made it worth its false positives.
        visible_retry_rest_m: the retry's fit is taken only when it rests as the learned
            object did: |``Check.lift_m``| within this, metres (negative: any; see
            :func:`retry_accepted`). The retry fits the visible points alone, which a larger
            same-coloured object or blob can hold a little above the table (a 7 cm cube's
            model in a corner of a 12 cm box of its colour: 2.96 mm; of the nine false
            positives the retry added in the dumps, a 3 mm limit refuses six; the other three
            lay 2.1-2.9 mm off, one of them a model learned from another object; the eight
            added finds inspected lay within 1.9 mm). Measured on the eleven eval-push dump
            sets of seeds 190-294 (models learned once from the tracker's replay, Table I
            recognised with each setting; similar/different/occluded/after-push-3 finds and
            false positives of 428/428/428/428/420 trials): retry off 383/366/378/374/13;
            retry on with any lift 389/382/383/380/22, with 0.003 387/380/380/380/16, 0.0025
            387/381/380/380/15, 0.002 387/381/380/380/14. Chosen on these sets, so held-out
            figures are in the issue's notes.
        merge_views: learning after a push that verified the object moving keeps the earlier
            model's points that the push's motion carries onto a surface of their colour the
            frame sees off the new segmentation and joined to it in the image (no depth jump
            between): the part of the object the new mask missed (see
            :func:`learn_after_push`). The descriptor histogram stays the new mask's.
        merge_max_conflict: … only when at most this share of the earlier points, moved,
            are contradicted by the frame (in front of the surface seen, or seen on another
            colour): an earlier mask that held part of a neighbour (push-1 false positives
            0.25-0.64 in the eval-push dumps) has 0.13-0.40 contradicted, clean ones that
            add points 0.01-0.03;
        merge_min_share: … and when the points added number at least this share of the new
            model's (fewer are stray points: two on a touching same-coloured cube joined its
            surface to the match and failed the box check) …
        merge_max_share: … and at most this share (more is something that moved with the
            object).
        max_colour_violations: a match with more than this share of its visible points in
            front of a seen surface of their own colour (1: off) is accepted only when it
            rests where the learned object stood: its lowest points (5th percentile of the
            height) within ``rest_tolerance_m`` of the learned ones'. A same-coloured object
            of another shape (or the object fitted tilted into a blob of its colour) has
            the model poke out of its surface: in the eval-push dumps the false positives
            fitted at 4.7-5.5 mm had 0.26-0.36 of their points so and sat 3.5-27 mm higher
            than learned; true finds with as many (0.28-0.35: an occluded object) rest
            within 2 mm. Violations in front of another colour (the background behind a
            turned object's edge) do not count: over all violations the same test trades
            finds for false positives (> 0.3 rejected: 5 of 19 false positives over eight
            dump sets, but 3/279 similar, 10/259 different and 6/254 occluded finds lost).
            Measured 0.25 vs off on the eight eval-push dump sets (``bench_push_offline.py
            DIR --json EVAL --recognition``; similar/different/occluded finds and false
            positives, counts): seeds 130-134 35/30/29/3 of 40/40/40/36 -> 35/31/29/1,
            140-144 31/29/30/3 of 38 -> 31/29/30/2, 80-84 39/36/36/1 of 40/40/40/39 ->
            39/36/36/0; 70-74, 90-94, 100-104, 110-114 and 120-124 unchanged (these five
            from replaying every candidate fit offline, which gives the bench's figures);
            over all 313 trials 280/259/256/19 -> 280/260/256/15 (false-positive rate
            0.062 -> 0.049). Plateau: 0.22-0.25 with a 2-3.5 mm tolerance give the same.
            Ground-truth masks (``bench_recognition.py --mask gt --seeds 0-9 --dset
            max_colour_violations=1.0``): 0.946/0.950/0.950/0.000 both ways. Not taken, a
            trade: also rejecting fits turned more than 30° whose bottom is over 15 mm off
            (cubes fitted on their side into a same-coloured object) removes one more false
            positive but loses an occluded find (seeds 90-94 and 110-114 worse).
        rest_tolerance_m: see ``max_colour_violations``, metres.
        max_sunk: a fit with more than this share of the learned points (moved) lower than
            ``sink_tolerance_m`` under the supporting plane is no match (1: off). An object
            rests on the table, never in it, but a point under the table is hidden from the
            camera like one turned away, so the visibility tests let such a fit through: a
            model fitted with its top part into a same-coloured surface, the rest sunk into
            the table. Replayed Table I (``bench_push_offline.py DIR --recognition -v``) on
            the seventeen eval-push dump sets of seeds 520-684 (only a chosen fit with
            ``lift_m`` under -18 mm can sink this far, and all 28 trials with a chosen fit
            under -5 mm were replayed): of the 114 such fits, the true finds had at most
            0.03 sunk (seed 604 obj 4, a different view), fits on another object 0.06-0.38;
            0.05: 2 false positives fewer (630 obj 1, 634 obj 4) and 1 occluded find more
            (634 obj 4, on the wrong object before), none fewer; at 0.1 634 obj 4's false
            positive stays. Held out, seeds 690-724 (about 750 outcomes): none changed.
        sink_tolerance_m: see ``max_sunk``, metres.
        prefer_clean: a fit that passes but is not :func:`clean` (more than
            ``clear_violations`` of its visible points in front of the seen surface, or
            resting more than ``rest_tolerance_m`` off where the learned object stood) is
            fitted again on its visible points (``visible_retry_violations``), and when that
            does not pass either the search goes on for a clean fit in the later windows;
            the first loose fit is the answer only when none comes (:func:`choose`; off: the
            first fit that passes). In the eval-push dumps a loose pass lay on a neighbour
            (seed 290 obj 1: violations 0.23, 2.7 cm high, at a window ranked before the
            object's own) or slid off a partly hidden object (seed 302 obj 1: violations
            0.26, 2.5 cm off) where the object's clean fit came later; one find was lost to
            a clean fit elsewhere (seed 284 obj 1, different view). It cannot add a false
            positive: where the object is absent a loose pass is found either way.
        box_colour_edges: the surface of the box test is also cut where neighbouring pixels
            differ in colour by more than ``colour_tolerance``, so a many-coloured object's
            faces join its neighbours only through the colour they share at the seam (seed
            334 obj 3: a Rubik's cube joined, through its red top, to a yellow box it
            touched, 59 % of the surface outside its box at the true pose; 0 with the cut).
            The cut pixels leave the surface too, which can raise the share outside for a
            textured object beside a plain one (seed 280 obj 2 after push 3).
        box_crease_deg: the surface of the box test is also cut at concave creases, where
            the surface normals of neighbouring pixels differ by more than this angle and
            turn towards each other across the step (0: off): a same-coloured
            neighbour the object touches joins its faces across an inner corner with no
            depth jump (the back edge of a cube's top against the front face of a box
            behind it), while a larger object the model was fitted into continues the
            match's faces, or turns away from the camera at its own (convex) edges. Found on
            seed 541 (a blue cube against a blue wood block: true fits at 1.7-2.6 mm had
            0.42-0.48 of the surface outside the box). Replayed Table I
            (``bench_push_offline DIR --json EVAL --recognition``, against the eval's own
            outcomes, 0 -> 35°) on sixteen eval-push dump sets of seeds 440-594 (about
            3000 outcomes): 10 finds more (seed 541 obj 1 x2, obj 2: 3 similar, 2
            different, 2 occluded; 484, 511, 573: after push 3), none fewer, false
            positives unchanged; per frame (48 frames of seeds 540-544, paired) median
            time ratio 0.99.
        Both measured together against both off on the fourteen eval-push dump sets of seeds
        240-374 (models learned once from the tracker's replay, Table I recognised with each
        setting and scored as the eval does; similar/different/occluded/after-push-3 finds
        of 542 and false positives of 535): 507/501/491/502/16 -> 511/504/498/504/16. Of
        the frames that changed on nine of the sets, prefer_clean alone gained 7 and lost 1,
        box_colour_edges alone gained 9 and lost 1. Per frame (200 frames of seeds 340-344,
        paired): median 0.129 -> 0.136 s, 90th percentile 1.39 -> 1.87 s.
    """

    n_clusters: int = 10
    offsets_px: tuple[tuple[int, int], ...] = ((0, 3), (3, 0), (3, 3), (3, -3))
    derivative_weight: float = 2.0
    outlier_factor: float = 1.5
    stride_fraction: float = 0.25
    min_intersection: float = 0.45
    max_candidates: int = 8
    accept_distance_m: float = 0.0055
    clear_distance_m: float = 0.007
    clear_violations: float = 0.2
    min_height_m: float = 0.008
    icp_points: int = 600
    yaw_starts_rad: tuple[float, ...] = (0.0, np.pi / 2, np.pi, -np.pi / 2)
    depth_tolerance_m: float = 0.01
    min_visible: float = 0.3
    min_inliers: float = 0.8
    colour_tolerance: float = 0.08
    depth_jump_m: float = 0.01
    box_margin_m: float = 0.015
    max_outside: float = 0.04
    box_learned_extent: float = 0.4
    box_colour_mass: float = 0.9
    box_learned_view: bool = True
    box_hidden_to_table: bool = True
    box_colour_edges: bool = True
    box_crease_deg: float = 35.0
    colour_candidates: int = 3
    colour_first: bool = False
    colour_bins: int = 16
    colour_mass: float = 0.9
    region_min_share: float = 0.2
    region_max_share: float = 3.0
    region_min_similarity: float = 0.5
    visible_refinements: int = 0
    visible_icp: bool = False
    visible_retry_violations: float = 0.1
    visible_retry_rest_m: float = 0.002
    merge_views: bool = True
    merge_max_conflict: float = 0.1
    merge_min_share: float = 0.05
    merge_max_share: float = 0.5
    max_colour_violations: float = 0.25
    rest_tolerance_m: float = 0.003
    max_sunk: float = 0.05
    sink_tolerance_m: float = 0.01
    prefer_clean: bool = True


@dataclass
class ObjectModel:
    """A learned object.

    Attributes:
        centres: (k, 4) float64 receptive-field cluster centres.
        radius: mean distance of training pixels to their centre.
        histogram: (k * k,) float64 normalised co-occurrence histogram.
        window_px: (h, w) bounding box of the training region, pixels.
        points_world: (N, 3) float64 learned RGB-D points, world frame.
        chroma: (N, 3) their normalised RGB.
        version: :data:`DESCRIPTOR_VERSION` of the feature definition.
        view: where the camera saw the object from when it was learned (None: unknown).
        outside_learned: the share of the surface of the object's colours joined to the
            learned points in the frame they were learned from that lay outside their box
            (:func:`learned_outside`): more than 0 when the mask held only part of the
            object, or a touching neighbour of its colour stood there.
    """

    centres: np.ndarray
    radius: float
    histogram: np.ndarray
    window_px: tuple[int, int]
    points_world: np.ndarray
    chroma: np.ndarray
    version: int = DESCRIPTOR_VERSION
    view: LearnedView | None = None
    outside_learned: float = 0.0


@dataclass(frozen=True)
class LearnedView:
    """The camera's view of a learned object: what it could and could not have seen then.

    Attributes:
        depth: (H*W,) float32 depth of every pixel along the camera axis, metres (NaN
            where invalid).
        K: (3, 3) intrinsics.
        T_world_cam: (4, 4) camera pose.
        image_shape: (H, W).
        table_z: height (world z) of the supporting plane under the learned points, metres
            (None: unknown).
    """

    depth: np.ndarray
    K: np.ndarray
    T_world_cam: np.ndarray
    image_shape: tuple[int, int]
    table_z: float | None = None

    @classmethod
    def of(
        cls, cloud: OrganisedCloud, plane: np.ndarray | None = None, at: np.ndarray | None = None
    ) -> LearnedView:
        """The view of a frame's cloud; with the supporting ``plane`` (4,) and a point ``at``
        (3,) above it, also the table's height there."""
        Tc = cloud.T_world_cam
        z = axis_depth(cloud.points_world, Tc).astype(np.float32)
        table_z = None
        if plane is not None and at is not None and abs(plane[2]) > 0.5:
            table_z = float(-(plane[3] + plane[0] * at[0] + plane[1] * at[1]) / plane[2])
        return cls(z, cloud.K.copy(), Tc.copy(), cloud.image_shape, table_z)

    def hidden(self, points_world: np.ndarray, tol_m: float) -> np.ndarray:
        """(N,) bool: the points lay more than ``tol_m`` behind the surface the camera saw
        (inside the image, with valid depth): the camera could not have seen them."""
        idx, inside = project(points_world, self.K, self.T_world_cam, self.image_shape)
        z = axis_depth(points_world, self.T_world_cam)
        z_seen = np.where(inside, self.depth[idx], np.nan)
        with np.errstate(invalid="ignore"):
            return np.asarray(z > z_seen + tol_m)


@dataclass
class Recognition:
    """The outcome of looking for an object in a frame.

    Attributes:
        found: whether a window was confirmed.
        intersection: best histogram intersection of the confirmed (or best) window.
        distance_m: mean position + colour distance after ICP, metres (inf: none tried).
        T: (4, 4) float64 motion from the learned points to the found object.
        window: (row, col, h, w) of the window.
    """

    found: bool
    intersection: float
    distance_m: float
    T: np.ndarray
    window: tuple[int, int, int, int]
    check: Check | None = None


def receptive_fields(rgb: np.ndarray, derivative_weight: float) -> np.ndarray:
    """(H, W, 4) float64 features: chroma r, g; gradient magnitude; Laplacian of intensity.

    Args:
        rgb: (H, W, 3) float colour in 0…1.
        derivative_weight: scale of the two derivative channels.
    """
    img = rgb.astype(np.float32)
    s = np.maximum(img.sum(axis=2), 1e-3)
    r, g = img[..., 0] / s, img[..., 1] / s
    grey = cv2.GaussianBlur(img.mean(axis=2), (0, 0), 1.0)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.sqrt(gx * gx + gy * gy)
    lap = cv2.Laplacian(grey, cv2.CV_32F, ksize=3)
    f = np.stack([r, g, derivative_weight * mag, derivative_weight * lap], axis=-1)
    return f.astype(np.float64)


def _quantise(feat: np.ndarray, model_centres: np.ndarray, max_dist: float) -> np.ndarray:
    """(H, W) int label of the nearest centre, ``k`` where farther than ``max_dist``."""
    h, w, d = feat.shape
    flat = feat.reshape(-1, d)
    d2 = ((flat[:, None, :] - model_centres[None, :, :]) ** 2).sum(axis=2)
    lab = np.argmin(d2, axis=1)
    far = np.sqrt(d2[np.arange(len(flat)), lab]) > max_dist
    lab[far] = len(model_centres)
    return np.asarray(lab.reshape(h, w))


def _pair_codes(lab: np.ndarray, k: int, dy: int, dx: int) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric pair code per pixel for one offset (``-1`` where invalid) and the valid mask."""
    h, w = lab.shape
    a = lab[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)]
    b = lab[max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    code = lo * k + hi
    ok = (a < k) & (b < k)
    full = np.full((h, w), -1, dtype=np.int64)
    full[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)] = np.where(ok, code, -1)
    return full, full >= 0


def _histogram(
    lab: np.ndarray, mask: np.ndarray, k: int, offsets: tuple[tuple[int, int], ...]
) -> np.ndarray:
    hist = np.zeros(k * k)
    for dy, dx in offsets:
        code, ok = _pair_codes(lab, k, dy, dx)
        # both pixels of a pair must lie in the mask
        shifted = np.zeros_like(mask)
        h, w = mask.shape
        shifted[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)] = mask[
            max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)
        ]
        sel = ok & mask & shifted
        hist += np.bincount(code[sel], minlength=k * k)
    return np.asarray(hist / max(float(hist.sum()), 1.0))


def learn(
    cloud: OrganisedCloud,
    mask: np.ndarray,
    config: DescriptorConfig | None = None,
    seed: int = 0,
    plane: np.ndarray | None = None,
) -> ObjectModel:
    """Learn an object from its segmentation.

    Args:
        cloud: the frame's cloud.
        mask: (H, W) or (H*W,) bool segmentation of the object.
        config: parameters.
        seed: k-means seed.
        plane: (4,) the supporting plane (fitted when not given and needed:
            ``box_learned_extent``, ``box_hidden_to_table``).

    Raises:
        InputError: the mask holds too few valid pixels.
    """
    cfg = config or DescriptorConfig()
    h, w = cloud.image_shape
    m = np.asarray(mask, dtype=bool).reshape(h, w)
    m &= cloud.valid.reshape(h, w)
    n = int(m.sum())
    if n < 4 * cfg.n_clusters:
        raise InputError(
            f"cannot learn an object from {n} valid pixels (need {4 * cfg.n_clusters})"
        )
    feat = receptive_fields(cloud.rgb.reshape(h, w, 3), cfg.derivative_weight)
    samples = feat[m]
    rng = np.random.default_rng(seed)
    if len(samples) > 4000:
        samples = samples[rng.choice(len(samples), 4000, replace=False)]
    with threadpool_limits(limits=1):
        km = KMeans(n_clusters=cfg.n_clusters, n_init=2, random_state=seed).fit(samples)
    centres = np.asarray(km.cluster_centers_, dtype=np.float64)
    radius = float(np.mean(np.linalg.norm(samples - centres[km.labels_], axis=1))) + 1e-6
    lab = _quantise(feat, centres, cfg.outlier_factor * 3.0 * radius)
    hist = _histogram(lab, m, cfg.n_clusters, cfg.offsets_px)
    rows, cols = np.nonzero(m)
    win = (int(rows.max() - rows.min() + 1), int(cols.max() - cols.min() + 1))
    idx = np.flatnonzero(m.reshape(-1))
    pts = cloud.points_world[idx].copy()
    if plane is None and (cfg.box_learned_extent > 0.0 or cfg.box_hidden_to_table):
        plane = fit_support_plane(cloud)
    model = ObjectModel(
        centres,
        radius,
        hist,
        win,
        pts,
        cloud.chroma[idx].copy(),
        view=LearnedView.of(cloud, plane, pts.mean(axis=0)),
    )
    model.outside_learned = learned_outside(model, cloud, cfg, plane)
    return model


def learned_outside(
    model: ObjectModel,
    cloud: OrganisedCloud,
    config: DescriptorConfig | None = None,
    plane: np.ndarray | None = None,
) -> float:
    """The box test's ``outside`` of a model in the frame it was learned from, where it
    lies as learned (:func:`check_match` at the identity): the share of the surface of its
    colours joined to it that its box leaves out. 0 with ``box_learned_extent`` off.

    Args:
        model: the learned object.
        cloud: the frame it was learned from.
        config: parameters.
        plane: (4,) the supporting plane (fitted when not given).
    """
    cfg = config or DescriptorConfig()
    if cfg.box_learned_extent <= 0.0 or len(model.points_world) < 10:
        return 0.0
    usable = _usable(cloud, fit_support_plane(cloud) if plane is None else plane, cfg)
    idx = np.flatnonzero(usable)
    if len(idx) < 10:
        return 0.0
    icp = IcpConfig()
    tree = ColourTree(cloud.points_world[idx], cloud.chroma[idx], icp.colour_weight_m)
    chk = check_match(model.points_world, model.chroma, np.eye(4), cloud, tree, usable, cfg, icp)
    return chk.outside


def learn_after_push(
    model: ObjectModel | None,
    cloud: OrganisedCloud,
    analysis: PushAnalysis,
    config: DescriptorConfig | None = None,
) -> ObjectModel | None:
    """The model of a pushed object after one more push.

    Learned from the push's segmentation when the push verified the object moving (or when
    there is no model yet); otherwise the model learned after an earlier push stays: a push
    that lost the object has no segmentation, and one that moved nothing the tracker verified
    segments the object's old place projected into the new frame (off the object when it did
    move a little). With ``merge_views`` the new model also keeps the earlier one's points
    that the push's motion (the tracked object's) carries onto the object where the new
    segmentation missed it (:func:`_merge_views`): a push's mask sometimes loses a quarter
    of an object the previous one held whole.

    Args:
        model: the model learned so far (None: none yet).
        cloud: the frame after the push.
        analysis: the tracker's analysis of the push.
        config: parameters.
    """
    cfg = config or DescriptorConfig()
    mask = analysis.segment_mask
    if mask is None or not mask.any() or (model is not None and not analysis.objects):
        return model
    needs_plane = cfg.box_learned_extent > 0.0 or cfg.box_hidden_to_table
    plane = fit_support_plane(cloud) if needs_plane else None
    try:
        new = learn(cloud, mask, cfg, plane=plane)
    except InputError as exc:
        log.info("no descriptor from this push: %s", exc)
        return model
    if model is None or not cfg.merge_views:
        return new
    tid = analysis.objects[0].id
    T = next((o.T_motion for o in analysis.outcomes if o.accepted and o.hypothesis_id == tid), None)
    if T is None:
        return new
    merged = _merge_views(new, model, T, cloud, mask, cfg)
    if merged is not new:  # its box grew
        merged.outside_learned = learned_outside(merged, cloud, cfg, plane)
    return merged


def _merge_views(
    new: ObjectModel,
    old: ObjectModel,
    T: np.ndarray,
    cloud: OrganisedCloud,
    mask: np.ndarray,
    cfg: DescriptorConfig,
) -> ObjectModel:
    """``new`` with the points of ``old`` that, moved by the push's motion ``T``, this frame
    sees on a surface of their colour off the new mask, joined to it in the image: the part
    of the object the new segmentation missed (see :class:`DescriptorConfig`, ``merge_*``).

    Nothing is added when more than ``merge_max_conflict`` of the moved earlier points are
    contradicted by the frame (in front of the surface it saw, or seen on another colour):
    the earlier mask then held a part of a neighbour that did not move with the object.
    """
    moved = transform(T, old.points_world)
    idx, seen, violation = visibility(moved, cloud, cfg.depth_tolerance_m)
    in_mask = np.asarray(mask, dtype=bool).reshape(-1)[idx]
    same_colour = _same_colour(cloud, idx, old.chroma, cfg.colour_tolerance)
    if np.mean(violation | (seen & ~same_colour)) > cfg.merge_max_conflict:
        return new  # the earlier mask held something that did not move with the object
    keep = seen & same_colour & ~in_mask
    if keep.any():
        # only where it continues the new segmentation in the image (no depth jump between)
        h, w = cloud.image_shape
        m = np.asarray(mask, dtype=bool).reshape(-1).copy()
        m[idx[keep]] = True
        cut = _depth_cuts(_camera_depth(cloud), cfg.depth_jump_m)
        joinable = (m.reshape(h, w) & ~cut).astype(np.uint8)
        _n, lab = cv2.connectedComponents(joinable, connectivity=8)
        flat = lab.reshape(-1)
        joined = np.unique(flat[np.asarray(mask, dtype=bool).reshape(-1)])
        keep &= np.isin(flat[idx], joined[joined > 0])
    n_new = len(new.points_world)
    if not cfg.merge_min_share * n_new <= keep.sum() <= cfg.merge_max_share * n_new:
        return new
    return replace(
        new,
        points_world=np.vstack([new.points_world, moved[keep]]),
        chroma=np.vstack([new.chroma, old.chroma[keep]]),
    )


@dataclass(frozen=True)
class Check:
    """How well a learned object, moved by a candidate motion, explains a frame.

    Each moved learned point is projected into the frame and compared with the surface the
    camera saw there: it is *hidden* when it lies behind that surface (turned away or covered
    by something in front) or outside the image, a *violation* when it lies in front of it
    (the camera would have seen it there) and *seen* otherwise.

    Attributes:
        visible: share of the learned points that are seen or violations.
        score_m: mean 6-D distance (position + weighted colour, truncated at the ICP
            correspondence limit) of the visible points to the frame, metres.
        inliers: share of the visible points closer than the inlier distance (6-D).
        violations: share of the visible points in front of the seen surface.
        extent: area of the depth-continuous surfaces of the object's colours that the
            matched image region belongs to, over the region's area: about 1 for the object,
            more when it was fitted into part of a larger blob of its colour (or turned).
        outside: share of those surfaces' points that, moved back to where the object was
            learned, fall outside the learned points' box (plus a margin): a blob larger
            than the object.
        colour_violations: share of the visible points that are violations in front of a
            surface of their own colour (see ``DescriptorConfig.max_colour_violations``).
        lift_m: how much higher the moved points' lowest part (5th percentile of their
            height, world z) lies than the learned points' (where the object stood), metres.
        sunk: share of the moved points more than ``DescriptorConfig.sink_tolerance_m``
            under the supporting plane (0 when no plane was given).
    """

    visible: float
    score_m: float
    inliers: float
    violations: float
    extent: float
    outside: float
    colour_violations: float = 0.0
    lift_m: float = 0.0
    sunk: float = 0.0


def _same_colour(
    cloud: OrganisedCloud, idx: np.ndarray, chroma: np.ndarray, tol: float
) -> np.ndarray:
    """(N,) bool: the frame's pixel ``idx`` of each point is of the point's colour (within
    ``tol`` in normalised RGB; never at a pixel without colour)."""
    frame_chroma = np.nan_to_num(cloud.chroma[idx], nan=np.inf)
    return np.asarray(np.linalg.norm(frame_chroma - chroma, axis=1) < tol)


def visibility(
    moved: np.ndarray, cloud: OrganisedCloud, tol_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat pixel index of each moved point, and whether it is *seen* (within ``tol_m`` of
    the surface the camera saw there along the ray) or a *violation* (in front of it); the
    rest are hidden (behind that surface, or outside the image or valid depth)."""
    idx, inside = cloud.project(moved)
    Tc = cloud.T_world_cam
    z = axis_depth(moved, Tc)
    z_seen = np.nan_to_num(axis_depth(cloud.points_world[idx], Tc), nan=np.inf)
    ok_px = inside & cloud.valid[idx]
    violation = ok_px & (z < z_seen - tol_m)
    seen = ok_px & (np.abs(z - z_seen) <= tol_m)
    return idx, seen, violation


def check_match(
    points: np.ndarray,
    chroma: np.ndarray,
    T: np.ndarray,
    cloud: OrganisedCloud,
    tree: ColourTree,
    usable: np.ndarray,
    config: DescriptorConfig,
    icp: IcpConfig,
    view: LearnedView | None = None,
    plane: np.ndarray | None = None,
) -> Check:
    """Measure a candidate motion of the learned points against a frame (see :class:`Check`).

    Args:
        points: (N, 3) learned points, world frame.
        chroma: (N, 3) their normalised RGB.
        T: (4, 4) candidate motion.
        cloud: the frame's cloud.
        tree: colour KD-tree of the frame's usable points.
        usable: (H*W,) bool, valid and above the table.
        config: descriptor parameters (tolerances).
        icp: colour weight and correspondence limit.
        view: the learned object's view (with ``box_learned_view``, what lies outside the
            learned box where the camera could not see then does not count).
        plane: (4,) the frame's supporting plane (unit normal up), for ``Check.sunk``.
    """
    h, w = cloud.image_shape
    moved = transform(T, points)
    idx, seen, violation = visibility(moved, cloud, config.depth_tolerance_m)
    vis = seen | violation
    n = max(1, len(points))
    if vis.sum() < 10:
        return Check(float(vis.sum() / n), icp.max_correspondence_m, 0.0, 1.0, np.inf, 1.0)
    dmax = icp.max_correspondence_m
    d, _ = tree.query(moved[vis], chroma[vis], dmax)
    trunc = np.minimum(d, dmax)
    seen_sil = np.zeros((h, w), np.uint8)
    srows, scols = np.divmod(idx[seen], w)
    seen_sil[srows, scols] = 1
    closed = cv2.morphologyEx(seen_sil, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    bins = config.colour_bins
    main = _main_colours(chroma, bins, config.box_colour_mass)[_colour_bin(chroma, bins)]
    ext, comp = _extent(closed > 0, chroma[main], cloud, usable, config)
    outside = 1.0
    if len(comp):
        # the surface found, taken back to where the object was learned, must fit its box
        back = transform(np.linalg.inv(T), cloud.points_world[comp])
        lo = points.min(axis=0) - config.box_margin_m
        hi = points.max(axis=0) + config.box_margin_m
        off_box = np.any((back < lo) | (back > hi), axis=1)
        if view is not None and config.box_learned_view:
            # the object may extend where the camera could not see it when it was learned,
            # but not below the table it stood on (hidden too; world z is up)
            floor = lo[2]
            if config.box_hidden_to_table and view.table_z is not None:
                floor = min(floor, view.table_z)
            above = back[:, 2] >= floor
            off_box &= ~(above & view.hidden(back, config.depth_tolerance_m))
        outside = float(np.mean(off_box))
    own = violation & _same_colour(cloud, idx, chroma, config.colour_tolerance)
    sunk = 0.0
    if plane is not None:
        sunk = float(np.mean(moved @ plane[:3] + plane[3] < -config.sink_tolerance_m))
    return Check(
        visible=float(vis.sum() / n),
        score_m=float(np.mean(trunc)),
        inliers=float(np.mean(d < icp.inlier_m)),
        violations=float(violation.sum() / vis.sum()),
        extent=ext,
        outside=outside,
        colour_violations=float(own.sum() / vis.sum()),
        lift_m=float(np.percentile(moved[:, 2], 5) - np.percentile(points[:, 2], 5)),
        sunk=sunk,
    )


def _extent(
    region: np.ndarray,
    chroma: np.ndarray,
    cloud: OrganisedCloud,
    usable: np.ndarray,
    config: DescriptorConfig,
) -> tuple[float, np.ndarray]:
    """Area of the depth-continuous (with ``box_colour_edges``, also colour-continuous)
    surfaces of the object's colours touching ``region``.

    Over the area of ``region`` itself (both counted on pixels of the object's colours),
    within a window three times the region's size; and the flat pixel indices of those
    surfaces.
    """
    h, w = cloud.image_shape
    rows, cols = np.nonzero(region)
    none = np.zeros(0, dtype=np.int64)
    if not len(rows):
        return float("inf"), none
    rh, rw = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    r0, r1 = max(0, rows.min() - rh), min(h, rows.max() + rh + 1)
    c0, c1 = max(0, cols.min() - rw), min(w, cols.max() + rw + 1)
    sub = np.zeros((h, w), dtype=bool)
    sub[r0:r1, c0:c1] = True
    flat = np.flatnonzero(sub.reshape(-1) & usable)
    ok = np.zeros(h * w, dtype=bool)
    if len(flat):
        d, _ = cKDTree(chroma).query(
            cloud.chroma[flat], distance_upper_bound=config.colour_tolerance
        )
        ok[flat[np.isfinite(d)]] = True
    zz = _camera_depth(cloud)[r0:r1, c0:c1]
    jump = _edge_pixels(
        np.abs(np.diff(zz, axis=1)), np.abs(np.diff(zz, axis=0)), config.depth_jump_m
    )
    if config.box_colour_edges:
        # and where the colour changes: a many-coloured object's faces are joined only
        # through the object itself, not through a neighbour of one of its colours
        cc = np.nan_to_num(cloud.chroma.reshape(h, w, 3)[r0:r1, c0:c1], nan=0.0)
        dc_r = np.linalg.norm(np.diff(cc, axis=1), axis=2)
        dc_d = np.linalg.norm(np.diff(cc, axis=0), axis=2)
        jump |= _edge_pixels(dc_r, dc_d, config.colour_tolerance)
    if config.box_crease_deg > 0.0:
        jump |= concave_creases(
            cloud.points_world.reshape(h, w, 3)[r0:r1, c0:c1],
            cloud.T_world_cam[:3, 3],
            config.box_crease_deg,
        )
    mask = ok.reshape(h, w)[r0:r1, c0:c1] & ~jump
    _n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
    reg = region[r0:r1, c0:c1] & mask
    if not reg.any():
        return float("inf"), none
    touched = np.unique(lab[reg])
    touched = touched[touched > 0]
    comp = np.isin(lab, touched)
    rr, cc = np.nonzero(comp)
    return float(comp.sum() / reg.sum()), (rr + r0) * w + (cc + c0)


def concave_creases(points: np.ndarray, camera: np.ndarray, max_deg: float) -> np.ndarray:
    """(H, W) bool: pixels of an organised (H, W, 3) cloud on either side of a concave
    crease, where the surface normals (of each pixel's forward differences, turned towards
    ``camera``, (3,)) of neighbouring pixels differ by more than ``max_deg`` and turn towards
    each other across the step (``(n_b - n_a) . (p_b - p_a) < 0``: on the whole each pixel
    lies in front of the other's tangent plane): an inner corner, where one surface meets
    another that rises behind it. An object's own edges seen from outside are convex and
    not cut. Pixels without a normal (an invalid neighbour) are not cut."""
    h, w = points.shape[:2]
    normals = np.full((h, w, 3), np.nan)
    if h >= 2 and w >= 2:
        p = points[:-1, :-1]
        n = np.cross(points[:-1, 1:] - p, points[1:, :-1] - p)
        with np.errstate(invalid="ignore", divide="ignore"):
            n = n / np.linalg.norm(n, axis=2, keepdims=True)
            towards = np.sum(n * (np.asarray(camera, dtype=np.float64) - p), axis=2)
        normals[:-1, :-1] = np.where(towards[..., None] < 0.0, -n, n)
    cos_max = np.cos(np.radians(max_deg))

    def step(na: np.ndarray, nb: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            bent = np.sum(na * nb, axis=2) < cos_max
            concave = np.sum((nb - na) * (pb - pa), axis=2) < 0.0
        cut: np.ndarray = (bent & concave).astype(np.float64)  # nan compares false: not cut
        return cut

    right = step(normals[:, :-1], normals[:, 1:], points[:, :-1], points[:, 1:])
    down = step(normals[:-1, :], normals[1:, :], points[:-1, :], points[1:, :])
    return _edge_pixels(right, down, 0.5)


def _edge_pixels(step_right: np.ndarray, step_down: np.ndarray, limit: float) -> np.ndarray:
    """(H, W) bool: pixels on either side of a step above ``limit`` to their right
    neighbour (``step_right``, (H, W-1)) or the one below (``step_down``, (H-1, W))."""
    h, w = step_down.shape[0] + 1, step_right.shape[1] + 1
    edge = np.zeros((h, w), dtype=bool)
    right, down = step_right > limit, step_down > limit
    edge[:, 1:] |= right
    edge[:, :-1] |= right
    edge[1:, :] |= down
    edge[:-1, :] |= down
    return edge


def _camera_depth(cloud: OrganisedCloud) -> np.ndarray:
    """(H, W) depth of every pixel along the camera's axis, metres (0 where invalid)."""
    h, w = cloud.image_shape
    z = axis_depth(cloud.points_world, cloud.T_world_cam)
    return np.asarray(np.nan_to_num(z, nan=0.0).reshape(h, w))


def _depth_cuts(z: np.ndarray, jump_m: float) -> np.ndarray:
    """(H, W) bool: pixels whose depth differs by more than ``jump_m`` from the pixel left
    of or above them (so that connected regions split there)."""
    cut = np.zeros(z.shape, dtype=bool)
    cut[:, 1:] |= np.abs(np.diff(z, axis=1)) > jump_m
    cut[1:, :] |= np.abs(np.diff(z, axis=0)) > jump_m
    return cut


def accepted(c: Check, config: DescriptorConfig, outside_learned: float = 0.0) -> bool:
    """Whether a candidate passes every test of :class:`DescriptorConfig` (for a model whose
    own surface left ``outside_learned`` outside its box when it was learned)."""
    allowance = 0.0
    if clean(c, config):
        # a clean fit resting as the object rested (see box_learned_extent)
        allowance = max(0.0, min(config.box_learned_extent, outside_learned))
    close = c.score_m < config.accept_distance_m or (
        c.score_m < config.clear_distance_m and c.violations <= config.clear_violations
    )
    return (
        c.visible >= config.min_visible
        and close
        and c.inliers >= config.min_inliers
        and c.outside <= config.max_outside + allowance
        and c.sunk <= config.max_sunk
        and (
            c.colour_violations <= config.max_colour_violations
            or abs(c.lift_m) <= config.rest_tolerance_m
        )
    )


def clean(c: Check, config: DescriptorConfig) -> bool:
    """Whether a fit is clean: at most ``clear_violations`` of its visible points in front of
    the seen surface, resting as the learned object did (|lift| within ``rest_tolerance_m``)."""
    return c.violations <= config.clear_violations and abs(c.lift_m) <= config.rest_tolerance_m


def retry_accepted(c: Check, config: DescriptorConfig, outside_learned: float = 0.0) -> bool:
    """Whether a fit of the visible-points retry (``visible_retry_violations``) is taken: it
    passes :func:`accepted`, has at most ``visible_retry_violations`` and rests as the
    learned object did (|lift| within ``visible_retry_rest_m``)."""
    return (
        accepted(c, config, outside_learned)
        and c.violations <= config.visible_retry_violations
        and (config.visible_retry_rest_m < 0.0 or abs(c.lift_m) <= config.visible_retry_rest_m)
    )


def _colour_bin(chroma: np.ndarray, bins: int) -> np.ndarray:
    """(N,) int (r, g) chromaticity bin of each colour (as :func:`chroma_histogram` bins)."""
    cell = np.clip((chroma[:, :2] * bins).astype(np.int64), 0, bins - 1)
    return np.asarray(cell[:, 0] * bins + cell[:, 1])


def _main_colours(chroma: np.ndarray, bins: int, mass: float) -> np.ndarray:
    """(bins * bins,) bool: the most frequent (r, g) bins of ``chroma`` holding ``mass`` of
    it (every occupied bin for 1)."""
    hist = chroma_histogram(chroma, bins)
    order = np.argsort(-hist)
    n_keep = int(np.searchsorted(np.cumsum(hist[order]), mass)) + 1
    colours = np.zeros(bins * bins, dtype=bool)
    colours[order[:n_keep]] = True
    return colours & (hist > 0)


def colour_regions(
    model: ObjectModel,
    cloud: OrganisedCloud,
    usable: np.ndarray,
    config: DescriptorConfig,
) -> list[tuple[float, np.ndarray]]:
    """Depth-continuous image regions of the object's colours, of plausible size.

    The learned points' (r, g) chromaticity histogram is back-projected onto the frame: a
    usable pixel is of the object's colours when its bin is among the most frequent ones
    holding ``colour_mass`` of the learned points. Those pixels, split where the depth
    jumps, form connected regions; a region holding ``region_min_share`` … ``region_max_share``
    times the learned pixel count whose histogram resembles the object's is a candidate.

    Args:
        model: from :func:`learn`.
        cloud: the frame's cloud.
        usable: (H*W,) bool, valid and above the table.
        config: parameters.

    Returns:
        ``(score, flat pixel indices)`` per region, best first: the histogram similarity
        times the region's size relative to the learned object's (at most 1).
    """
    h, w = cloud.image_shape
    bins = config.colour_bins
    hm = chroma_histogram(model.chroma, bins)
    colours = _main_colours(model.chroma, bins, config.colour_mass)
    member = usable & colours[_colour_bin(np.nan_to_num(cloud.chroma, nan=0.0), bins)]
    cut = _depth_cuts(_camera_depth(cloud), config.depth_jump_m)
    mask = member.reshape(h, w) & ~cut
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
    n_model = len(model.points_world)
    lo, hi = config.region_min_share * n_model, config.region_max_share * n_model
    out: list[tuple[float, np.ndarray]] = []
    flat_lab = lab.reshape(-1)
    for i in range(1, n):
        area = int(stats[i, cv2.CC_STAT_AREA])
        if not lo <= area <= hi:
            continue
        pix = np.flatnonzero(flat_lab == i)
        sim = bhattacharyya(hm, chroma_histogram(cloud.chroma[pix], bins))
        if sim >= config.region_min_similarity:
            out.append((sim * min(1.0, area / max(1, n_model)), pix))
    out.sort(key=lambda r: -r[0])
    return out


@dataclass(frozen=True)
class Candidate:
    """A window where the learned object may be.

    Attributes:
        window: (row, col, h, w).
        intersection: histogram intersection of the window's RFCH with the model's.
        pixels: flat indices of the pixels whose points seed ICP: the window's pixels of
            the object's receptive fields, or the colour region.
        source: ``"descriptor"`` (a best window of the RFCH scan) or ``"colour"`` (centred on
            a region of :func:`colour_regions`).
    """

    window: tuple[int, int, int, int]
    intersection: float
    pixels: np.ndarray
    source: str


@dataclass
class _Scan:
    candidates: list[Candidate]
    best_intersection: float
    usable: np.ndarray
    window_px: tuple[int, int]


def _usable(cloud: OrganisedCloud, plane: np.ndarray, cfg: DescriptorConfig) -> np.ndarray:
    """(H*W,) bool: valid pixels more than ``min_height_m`` above the supporting plane."""
    height = np.nan_to_num(cloud.points_world @ plane[:3] + plane[3], nan=-1.0)
    return np.asarray(cloud.valid & (height > cfg.min_height_m))


def _scan(
    model: ObjectModel, cloud: OrganisedCloud, plane: np.ndarray, cfg: DescriptorConfig
) -> _Scan:
    h, w = cloud.image_shape
    k = len(model.centres)
    feat = receptive_fields(cloud.rgb.reshape(h, w, 3), cfg.derivative_weight)
    lab = _quantise(feat, model.centres, cfg.outlier_factor * 3.0 * model.radius)
    usable_flat = _usable(cloud, plane, cfg)
    usable = usable_flat.reshape(h, w)
    lab = np.where(usable, lab, k)
    # integral images of pair counts per histogram bin
    counts = np.zeros((k * k, h + 1, w + 1), dtype=np.float32)
    for dy, dx in cfg.offsets_px:
        code, ok = _pair_codes(lab, k, dy, dx)
        rr, cc = np.nonzero(ok)
        np.add.at(counts, (code[rr, cc], rr + 1, cc + 1), 1.0)
    used = np.flatnonzero(model.histogram > 0)
    integ = counts[used].cumsum(axis=1).cumsum(axis=2)
    total = counts.sum(axis=0).cumsum(axis=0).cumsum(axis=1)
    wh, ww = min(model.window_px[0], h), min(model.window_px[1], w)
    min_pairs = 0.2 * max(1.0, float(model.histogram.size))

    def intersections(R: np.ndarray, C: np.ndarray) -> np.ndarray:
        def box(a: np.ndarray) -> np.ndarray:
            return np.asarray(
                a[..., R + wh, C + ww] - a[..., R, C + ww] - a[..., R + wh, C] + a[..., R, C]
            )

        n_pairs = box(total)
        win_hist = box(integ) / np.maximum(n_pairs, 1.0)[None, :]
        inter = np.minimum(win_hist, model.histogram[used][:, None]).sum(axis=0)
        return np.asarray(np.where(n_pairs < min_pairs, 0.0, inter))

    sy = max(1, int(wh * cfg.stride_fraction))
    sx = max(1, int(ww * cfg.stride_fraction))
    R2, C2 = np.meshgrid(np.arange(0, h - wh + 1, sy), np.arange(0, w - ww + 1, sx), indexing="ij")
    R, C = R2.ravel(), C2.ravel()
    inter = intersections(R, C)
    order = np.argsort(-inter)
    best = float(inter[order[0]]) if len(order) else 0.0
    of_object = (usable & (lab < k)).reshape(-1)

    def near(r: int, c: int, taken: list[Candidate]) -> bool:
        return any(abs(r - t.window[0]) < wh // 2 and abs(c - t.window[1]) < ww // 2 for t in taken)

    colour: list[Candidate] = []
    if cfg.colour_candidates > 0:
        for _score, pix in colour_regions(model, cloud, usable_flat, cfg):
            if len(colour) >= cfg.colour_candidates:
                break
            rows, cols = np.divmod(pix, w)
            cy = (int(rows.min()) + int(rows.max())) // 2
            cx = (int(cols.min()) + int(cols.max())) // 2
            r = int(np.clip(cy - wh // 2, 0, h - wh))
            c = int(np.clip(cx - ww // 2, 0, w - ww))
            if near(r, c, colour):
                continue
            i_rc = intersections(np.array([r]), np.array([c]))
            colour.append(Candidate((r, c, wh, ww), float(i_rc[0]), pix, "colour"))
    scanned: list[Candidate] = []
    for j in order:
        if inter[j] < cfg.min_intersection or len(scanned) >= cfg.max_candidates:
            break
        r, c = int(R[j]), int(C[j])
        if near(r, c, scanned) or (cfg.colour_first and near(r, c, colour)):
            continue  # non-maximum suppression; a colour region's window covers it
        win = np.zeros((h, w), dtype=bool)
        win[r : r + wh, c : c + ww] = True
        pix = np.flatnonzero(win.reshape(-1) & of_object)
        scanned.append(Candidate((r, c, wh, ww), float(inter[j]), pix, "descriptor"))
    if cfg.colour_first:
        merged = sorted(colour + scanned, key=lambda x: -x.intersection)
    else:
        merged = scanned + colour
    return _Scan(merged, best, usable_flat, (wh, ww))


def candidate_windows(
    model: ObjectModel,
    cloud: OrganisedCloud,
    plane: np.ndarray,
    config: DescriptorConfig | None = None,
) -> list[Candidate]:
    """The windows :func:`recognise` confirms, in the order it tries them."""
    return _scan(model, cloud, plane, config or DescriptorConfig()).candidates


def _icp(
    points: np.ndarray,
    chroma: np.ndarray,
    tree: ColourTree,
    T: np.ndarray,
    icp: IcpConfig,
    cloud: OrganisedCloud,
    cfg: DescriptorConfig,
    max_correspondence_m: float | None = None,
) -> np.ndarray:
    """Colour ICP of the learned points from ``T``; with ``cfg.visible_icp`` each iteration
    pairs only the points the camera can see under the current motion (seen, or in front
    of the seen surface; all of them while fewer than ``min_visible`` are)."""
    if not cfg.visible_icp:
        return colour_icp(points, chroma, tree, T, icp, max_correspondence_m).T
    step = replace(icp, max_iterations=1)
    prev = np.inf
    for _ in range(icp.max_iterations):
        _, seen, violation = visibility(transform(T, points), cloud, cfg.depth_tolerance_m)
        vis = seen | violation
        if vis.sum() < max(3, cfg.min_visible * len(points)):
            vis[:] = True
        res = colour_icp(points[vis], chroma[vis], tree, T, step, max_correspondence_m)
        T = res.T
        if prev < np.inf and prev - res.score_m <= icp.tolerance * prev:
            break
        prev = res.score_m
    return T


def choose(attempts: Iterable[Recognition], config: DescriptorConfig) -> Recognition | None:
    """The recognition among a window search's fits (taken in order, lazily): the first that
    passed and is :func:`clean`; with ``prefer_clean`` off, or when none is, the first that
    passed; when none passed, the closest fit with at least ``min_visible`` of the learned
    points seen (None: no such fit)."""
    first: Recognition | None = None
    closest: Recognition | None = None
    for r in attempts:
        if r.found:
            if r.check is None or not config.prefer_clean or clean(r.check, config):
                return r
            first = first or r  # a fit that passed loosely: a cleaner one may come later
        elif (
            first is None
            and r.check is not None
            and r.check.visible >= config.min_visible
            and (closest is None or r.distance_m < closest.distance_m)
        ):
            closest = r
    return first or closest


def recognise(
    model: ObjectModel,
    cloud: OrganisedCloud,
    plane: np.ndarray,
    config: DescriptorConfig | None = None,
    icp: IcpConfig | None = None,
) -> Recognition:
    """Look for a learned object in a frame.

    Windows of the learned object's image size are ranked by the histogram intersection of
    their RFCH with the model's; the best (non-overlapping) ones and, after them, those
    centred on regions of the object's colours (:func:`colour_regions`) are candidates
    (:func:`candidate_windows`). In each the learned points are registered by colour ICP
    from several turns (each result optionally registered again on its visible points,
    ``visible_refinements``), refined on its inliers and measured by
    :func:`check_match`; the first that passes :func:`accepted` is the object, or with
    ``prefer_clean`` the first :func:`clean` one that passes (see :func:`choose`).

    Args:
        model: from :func:`learn`.
        cloud: the frame's cloud.
        plane: (4,) supporting plane, unit normal up.
        config: descriptor parameters.
        icp: ICP parameters (colour weight, iterations).

    Raises:
        InputError: the model was made with another feature definition.
    """
    cfg = config or DescriptorConfig()
    icfg = icp or IcpConfig()
    if model.version != DESCRIPTOR_VERSION:
        raise InputError(
            f"object model version {model.version}, this code reads {DESCRIPTOR_VERSION}"
        )
    scan = _scan(model, cloud, plane, cfg)
    wh, ww = scan.window_px
    usable_flat = scan.usable
    best = Recognition(False, scan.best_intersection, np.inf, np.eye(4), (0, 0, wh, ww))
    valid_idx = np.flatnonzero(usable_flat)
    if len(valid_idx) < 10:
        return best
    tree = ColourTree(cloud.points_world[valid_idx], cloud.chroma[valid_idx], icfg.colour_weight_m)
    up = plane[:3]
    rng = np.random.default_rng(0)
    sel = np.arange(len(model.points_world))
    if len(sel) > cfg.icp_points:
        sel = np.sort(rng.choice(len(sel), cfg.icp_points, replace=False))
    mp, mc = model.points_world[sel], model.chroma[sel]
    search = IcpConfig(
        colour_weight_m=icfg.colour_weight_m,
        max_iterations=icfg.max_iterations,
        max_correspondence_m=icfg.max_correspondence_m,
        inlier_m=icfg.inlier_m,
        yaw_starts_rad=cfg.yaw_starts_rad,
        min_histogram_similarity=0.0,
    )

    def fit(T0: np.ndarray, c: DescriptorConfig) -> tuple[np.ndarray, Check]:
        T = _icp(mp, mc, tree, T0, search, cloud, c)
        for _ in range(c.visible_refinements):
            # again on the points the camera can see there: hidden ones pull the fit off
            _, seen, violation = visibility(transform(T, mp), cloud, c.depth_tolerance_m)
            vis = seen | violation
            if vis.sum() < 10:
                break
            T = _icp(mp[vis], mc[vis], tree, T, search, cloud, c)
        # refine on the pairs that fit (the rest may be hidden or occluded)
        d, _ = tree.query(transform(T, mp), mc, search.max_correspondence_m)
        keep = d < 2.0 * search.inlier_m
        if keep.sum() >= 10:
            T = _icp(mp[keep], mc[keep], tree, T, search, cloud, c, 2.0 * search.inlier_m)
        return T, check_match(mp, mc, T, cloud, tree, usable_flat, c, search, model.view, plane)

    retry = replace(cfg, visible_icp=True)

    def attempts() -> Iterator[Recognition]:
        """Each window's fits from each start, lazily (a Recognition per fit, ``found``: it
        passed)."""
        for cand in scan.candidates:
            pix = cand.pixels
            if len(pix) < 10:
                continue
            region = [(cloud.points_world[pix], cloud.chroma[pix])]
            for _name, T0 in initial_poses(mp, mc, region, up, search):
                T, chk = fit(T0, cfg)
                passed = accepted(chk, cfg, model.outside_learned)
                loose = passed and cfg.prefer_clean and not clean(chk, cfg)
                if (
                    (loose or not passed)
                    and not cfg.visible_icp
                    and cfg.visible_retry_violations >= 0.0
                ):
                    Tv, chk_v = fit(T0, retry)
                    if retry_accepted(chk_v, cfg, model.outside_learned):
                        T, chk, passed = Tv, chk_v, True
                yield Recognition(passed, cand.intersection, chk.score_m, T, cand.window, chk)

    return choose(attempts(), cfg) or best
