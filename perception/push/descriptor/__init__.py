"""Learning and recognising a segmented object (paper §IV-D, §V-D).

The modules: :mod:`.config` (:class:`DescriptorConfig`), :mod:`.rfch` (the descriptor and the
learned model), :mod:`.check` (measuring a candidate fit), :mod:`.learning` and :mod:`.search`
(recognition). Their public names are exported here.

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

from perception.push.descriptor.check import (
    Check,
    accepted,
    check_match,
    clean,
    concave_creases,
    retry_accepted,
    visibility,
)
from perception.push.descriptor.config import DescriptorConfig
from perception.push.descriptor.learning import learn, learn_after_push, learned_outside
from perception.push.descriptor.rfch import (
    DESCRIPTOR_VERSION,
    LearnedView,
    ObjectModel,
    receptive_fields,
)
from perception.push.descriptor.search import (
    Candidate,
    Recognition,
    candidate_windows,
    choose,
    colour_regions,
    icp_fit,
    recognise,
)

__all__ = [
    "DESCRIPTOR_VERSION",
    "Candidate",
    "Check",
    "DescriptorConfig",
    "LearnedView",
    "ObjectModel",
    "Recognition",
    "accepted",
    "candidate_windows",
    "check_match",
    "choose",
    "clean",
    "colour_regions",
    "concave_creases",
    "icp_fit",
    "learn",
    "learn_after_push",
    "learned_outside",
    "receptive_fields",
    "recognise",
    "retry_accepted",
    "visibility",
]
