"""The record of a search's attempts: a result that beat another takes the loser's
rejected candidates, detections (rejected with the reason it lost) and stage times --
the time of every attempt counts -- and its counts are recounted."""

from __future__ import annotations

from ..engine import SenseResult

__all__ = ["merge_attempt", "add_times", "recount", "n_primed"]


def n_primed(detector) -> int:
    """How many back-projections ``detector`` primed (0 before priming)."""
    return len(detector.primed) if detector.primed is not None else 0


def merge_attempt(winner: SenseResult, loser: SenseResult, reason: str, *,
                  loser_first: bool = True) -> SenseResult:
    """``winner`` (in place, returned) with the record of the attempt it beat: the
    loser's rejected candidates (before the winner's when ``loser_first``, the loser
    being the earlier attempt), then the loser's detections, rejected with ``reason``;
    the loser's stage times added (the time of every attempt counts); the counts
    recounted."""
    lost = list(loser.detections)
    for a in lost:
        a.valid, a.reason = False, reason
    loser.detections = []
    if loser_first:
        winner.rejected = list(loser.rejected) + list(winner.rejected) + lost
    else:
        winner.rejected = list(winner.rejected) + list(loser.rejected) + lost
    add_times(winner.times_ms, loser.times_ms)
    recount(winner)
    return winner


def add_times(dst: dict, src: dict) -> None:
    """Add the stage times ``src`` (ms) into ``dst`` (in place): the time of every
    attempt counts."""
    for k, v in src.items():
        dst[k] = dst.get(k, 0.0) + v


def recount(result: SenseResult) -> None:
    """``counts["accepted"]`` / ``["rejected"]`` after checks moved detections."""
    result.counts["accepted"] = len(result.detections)
    result.counts["rejected"] = len(result.rejected)
