"""Streams and the scene map (DESIGN.md §9): a Tracker that primes each frame with
what earlier frames found, robust fusion into tracks, the map in the fixed frame, and the
MCAP recording.

Single frames know nothing of it; it owns no I/O except :func:`run_track`'s outputs and
the :class:`Recorder`.
"""

from ._covariance import covariance_6x6, edge_covariance
from ._fusion import FusionParams, Measurement, Track
from ._map import SceneMap, write_json_atomic
from ._record import Recorder
from ._run import run_track
from ._tracker import FrameResult, Tracker, TrackerParams

__all__ = ["Tracker", "TrackerParams", "FrameResult", "SceneMap", "Track", "Measurement",
           "FusionParams", "edge_covariance", "covariance_6x6", "write_json_atomic",
           "run_track", "Recorder"]
