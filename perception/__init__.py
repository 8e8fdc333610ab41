"""interseg: perception package — from a frame to segments, what to ask about them, and what a
push showed (the algorithms are pure: numpy in, numpy out; only :mod:`perception.service`
talks to the bus).

Segmentation (dialog paper §IV): :mod:`perception.cloud` (frame → table-top cloud),
:mod:`perception.table` (the supporting plane), :mod:`perception.attention` (saliency,
fixations), :mod:`perception.mrf` (the MRF and α-expansion), :mod:`perception.merge`
(neighbours joined by a convex seam of one colour merged after the MRF),
:mod:`perception.segment` (the pipeline: ``segment_frame``, ``SegmentConfig``; ``impose_known``
for objects verified by pushing), :mod:`perception.comoving` (what moved with a pushed object),
:mod:`perception.known_objects` (verified objects that moved as one merged; a verified object
extended over what a push uncovered),
:mod:`perception.convexity` (convex-part seeds between touching and stacked objects),
:mod:`perception.baseline` (Euclidean clustering, for comparison); their helpers
:mod:`perception.gmm` (the MRF's colour mixtures), :mod:`perception.rows` (unique integer
rows, reductions along a short axis) and :mod:`perception.threads` (one BLAS/OpenMP thread
inside a block).

The dialog's side (§V): :mod:`perception.attributes` (colour names, places),
:mod:`perception.features` and :mod:`perception.ranker` (which segments are probably wrong),
:mod:`perception.crease_features` (its features from the creases inside a segment and along
its seams),
:mod:`perception.ranker_examples` (its training examples and labelling rule),
:mod:`perception.calibration` (reliability of its probabilities),
:mod:`perception.recalibration` (calibration maps chosen on held-out folds),
:mod:`perception.analysis`
(the scene model, what to ask, answers → re-segmentation), :mod:`perception.resegment`,
:mod:`perception.oracle` (a simulated person).

:mod:`perception.push` — segmentation by pushing (push paper): tracking what moved,
verification, the descriptor of a pushed object. :mod:`perception.metrics` — the scores;
:mod:`perception.categories` — the scene categories of the labelled data;
:mod:`perception.types` — the data the algorithms share; :mod:`perception.service` — the
perception node (``perception/*``).

The modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "analysis",
    "attention",
    "attributes",
    "baseline",
    "calibration",
    "categories",
    "cloud",
    "comoving",
    "convexity",
    "crease_features",
    "features",
    "gmm",
    "known_objects",
    "merge",
    "metrics",
    "mrf",
    "oracle",
    "push",
    "ranker",
    "ranker_examples",
    "recalibration",
    "resegment",
    "rows",
    "segment",
    "service",
    "table",
    "threads",
    "types",
]
