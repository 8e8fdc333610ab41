"""The stages of the push tracker (:class:`perception.push.tracker.PushTracker`), in the order
one push's after frame goes through them:

- :mod:`~perception.push.tracking.config`: :class:`TrackerConfig`, every parameter.
- :mod:`~perception.push.tracking.state`: what is carried from push to push, and which
  hypotheses a push is analysed for.
- :mod:`~perception.push.tracking.relocalisation`: the search of the after frame, colour-ICP
  relocalisation of each hypothesis and its verification and extension.
- :mod:`~perception.push.tracking.contest`: one place after the push for one place before it.
- :mod:`~perception.push.tracking.grouping`: accepted hypotheses grouped into objects, and
  which one is followed.
- :mod:`~perception.push.tracking.claims`: the followed object's points a neighbour that moved
  apart from it takes back.
- :mod:`~perception.push.tracking.geometry`: small point-set helpers they share.
"""

from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.relocalisation import SearchContext
from perception.push.tracking.state import TrackerState

__all__ = ["SearchContext", "TrackerConfig", "TrackerState"]
