"""Streams: the Tracker, the SceneMap, fusion, and the MCAP recording (DESIGN.md 9)."""

from ._record import Recorder

__all__ = ["Recorder"]
