"""Searches over scenes: the hierarchical search (the wall first, then the objects on it)
and the batch runner over a manifest."""

from ._batch import BatchDetector, read_manifest, run_batch, snapped_pose
from ._hierarchical import SearchResult, search

__all__ = ["search", "SearchResult", "BatchDetector", "read_manifest",
           "run_batch", "snapped_pose"]
