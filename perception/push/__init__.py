"""Segmentation by pushing (Schiebener, Ude & Asfour): hypotheses, change, colour ICP,
verification and accumulation, and a colour co-occurrence descriptor for recognition.

:class:`perception.push.session.PushSession` is the pipeline one pushed object goes through
(the perception service keeps one per object, ``interseg eval push`` drives it too); it runs a
:class:`perception.push.tracker.PushTracker` across the object's pushes and learns its
descriptor. :func:`analyse_push` is the one-shot form of a single push.

Where each step is computed: ``hypotheses`` (before the push), ``change``, ``colour_icp``
(relocalisation by colour ICP), ``verify`` (per-point verification and extension through
3-D balls), ``surface`` (extension through continuous surface),
``tracker`` with its stages in ``tracking/`` (state, relocalisation, contest, grouping, claims
between neighbours), and ``descriptor/`` (the RFCH model, its learning and the search for it).
Beside them: ``cloud`` (the organised cloud of a frame and its support plane), ``heightmap``,
``xmeans`` (clustering what changed), ``types`` (the data they share) and ``synthetic``
(rendered frames for the tests and benchmarks).
The measurements behind the parameters' defaults are in ``docs/tuning.md``.
"""

from perception.push.session import PushSession, PushStep, PushTrackingConfig
from perception.push.tracker import PushTracker, TrackerConfig, analyse_push
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis

__all__ = [
    "Hypothesis",
    "HypothesisOutcome",
    "PushAnalysis",
    "PushSession",
    "PushStep",
    "PushTracker",
    "PushTrackingConfig",
    "TrackerConfig",
    "analyse_push",
]
