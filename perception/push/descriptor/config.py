"""The parameters of the RFCH descriptor and of recognition (:class:`DescriptorConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
