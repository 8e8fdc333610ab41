"""The parameters of the RFCH descriptor and of recognition (:class:`DescriptorConfig`).

The measurements behind the defaults are in ``docs/tuning.md`` (section "Recognition").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DescriptorConfig:
    """Parameters of the RFCH descriptor and of recognition.

    Shares are fractions in 0–1; distances are metres.

    Attributes:
        n_clusters: receptive-field clusters (histogram is n × n, symmetric).
        offsets_px: pixel offsets whose pairs are counted.
        derivative_weight: scale of the derivative features relative to chroma.
        outlier_factor: pixels farther from every centre than this × the training radius are
            not counted.
        stride_fraction: window stride as a fraction of the window size.
        min_intersection: windows with a lower histogram intersection (0–1) are not
            confirmed.
        max_candidates: at most this many windows are confirmed by ICP.
        accept_distance_m: ICP acceptance: mean position + colour distance of the visible
            learned points, metres. 5.5 mm instead of the paper's 1 cm (stereo depth): on the
            twin's rendered depth true matches lie at 1–4 mm, other shapes of the same
            colour at 6–9 mm.
        clear_distance_m: a match between ``accept_distance_m`` and this is accepted too
            when at most ``clear_violations`` of its visible points lie in front of the seen
            surface: a wrong object fitted that loosely pokes out of the surface, a turned or
            textured true match rarely does.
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
            was learned from (``ObjectModel.outside_learned``), up to this much (0: none): a
            model learned from a mask holding part of the object has a box smaller than the
            object. Only for a :func:`~.check.clean` fit (few violations, resting within
            ``rest_tolerance_m`` of where the learned points lay), so a partial model fitted
            onto a similar-coloured object, which rests higher, gets no allowance.
        box_colour_mass: the found surface is of the object's main colours: the most
            frequent (r, g) bins holding this share of the learned points (1: any learned
            point's colour), so a few pixels of a neighbour in the learned mask do not join
            that neighbour to the match.
        box_learned_view: the found surface's points outside the box count only where the
            camera, when the object was learned, saw that place (off: everywhere): an object
            learned partly hidden (or turned) is larger than its learned points. Not below
            the table it stood on (see ``box_hidden_to_table``).
        box_hidden_to_table: what was hidden when the object was learned counts down to the
            table under it (``LearnedView.table_z``) instead of down to the learned points'
            lowest point (off): an object learned with its foot behind a lower neighbour has
            its foot in view wherever it is found.
        colour_candidates: besides the descriptor's windows, this many windows centred on
            regions of the object's colours are confirmed, after them (see
            :func:`~.search.colour_regions`).
        colour_bins: bins per axis of the (r, g) chromaticity histogram back-projected.
        colour_mass: the object's colours are the most frequent bins holding this share of
            its learned points (the rest: stray pixels of a mask off the object).
        region_min_share: a colour region must hold at least this share of the learned
            points' pixel count (a partly occluded object still does) …
        region_max_share: … and at most this multiple of it.
        region_min_similarity: and its chromaticity histogram must resemble the object's
            (Bhattacharyya coefficient, 0–1) at least this much.
        visible_retry_violations: a start whose fit (on every learned point) fails, or
            passes but is not clean, is fitted once more pairing only the learned points the
            camera can see under the current motion, and that fit is taken when it passes
            with at most this share of its visible points in front of the seen surface
            (negative: no retry). The hidden sides of a turned object pull an all-points fit
            off its true pose; a turned object's true pose has few violations (0.01–0.06).
        visible_retry_rest_m: the retry's fit is taken only when it rests as the learned
            object did: |``Check.lift_m``| within this, metres (negative: any; see
            :func:`~.check.retry_accepted`). A visible-points fit can sit a little above
            the table inside a larger same-coloured object; 2 mm keeps the added finds.
        merge_views: learning after a push that verified the object moving keeps the earlier
            model's points that the push's motion carries onto a surface of their colour the
            frame sees off the new segmentation and joined to it in the image (no depth jump
            between): the part of the object the new mask missed (see
            :func:`~.learning.learn_after_push`). The descriptor histogram stays the new
            mask's.
        merge_max_conflict: … only when at most this share of the earlier points, moved,
            are contradicted by the frame (in front of the surface seen, or seen on another
            colour): an earlier mask that held part of a neighbour is contradicted far more
            often than a clean one;
        merge_min_share: … and when the points added number at least this share of the new
            model's (fewer are stray points) …
        merge_max_share: … and at most this share (more is something that moved with the
            object).
        max_colour_violations: a match with more than this share of its visible points in
            front of a seen surface of their own colour (1: off) is accepted only when it
            rests where the learned object stood: its lowest points (5th percentile of the
            height) within ``rest_tolerance_m`` of the learned ones'. A same-coloured object
            of another shape has the model poke out of its surface and sits higher;
            violations in front of another colour (background behind a turned edge) do not
            count.
        rest_tolerance_m: see ``max_colour_violations``, metres.
        max_sunk: a fit with more than this share of the learned points (moved) lower than
            ``sink_tolerance_m`` under the supporting plane is no match (1: off): an object
            rests on the table, never in it, but a point under the table is hidden from the
            camera like one turned away, so the visibility tests alone let such a fit
            through.
        sink_tolerance_m: see ``max_sunk``, metres.
        prefer_clean: a fit that passes but is not :func:`~.check.clean` is fitted again on
            its visible points (``visible_retry_violations``), and when that does not pass
            either the search goes on for a clean fit in the later windows; the first loose
            fit is the answer only when none comes (:func:`~.search.choose`; off: the first
            fit that passes). It cannot add a false positive: where the object is absent a
            loose pass is found either way.
        box_colour_edges: the surface of the box test is also cut where neighbouring pixels
            differ in colour by more than ``colour_tolerance``, so a many-coloured object's
            faces join its neighbours only through the colour they share at the seam.
        box_crease_deg: the surface of the box test is also cut at concave creases, where
            the surface normals of neighbouring pixels differ by more than this angle
            (degrees) and turn towards each other across the step (0: off): a same-coloured
            neighbour the object touches joins its faces across an inner corner with no
            depth jump, while a larger object the model was fitted into continues the
            match's faces or turns away at its own (convex) edges.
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
    colour_bins: int = 16
    colour_mass: float = 0.9
    region_min_share: float = 0.2
    region_max_share: float = 3.0
    region_min_similarity: float = 0.5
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
