"""The unbound candidates' own-wall vote (fallback ``own-wall``; issue 16).

When the target is not found on the frame's wall (or no wall is found), each candidate
of the unbound search votes for the wall it lies on: the wall detector primed with the
candidate's own plane (:func:`._wall_hypotheses.own_wall`), where the foot is out of
view the frame's horizontal wall lines through it (:meth:`Detector._wall_from_lines`),
and with a frame wall also the candidate turned to that wall's yaw
(:meth:`Detector._parallel_wall`).  The first wall the target is found on again is the
result; a candidate whose wall is not found is kept or rejected by what contradicts a
wall under it (:meth:`Detector._no_wall_under`).  When nothing is kept and the floor is
out of view, the best rejected fits vote the same way (a faint switch's sliver).

:class:`OwnWallVote` holds one vote's bookkeeping (the candidates kept and rejected,
the failed searches' times, the back-projections primed); its steps are methods so
each rule reads on its own.  The parameters are the detector's
:class:`~._hierarchy.HierarchyParams`.
"""

from __future__ import annotations

import time
from dataclasses import replace

from ._attempts import add_times, merge_attempt, n_primed, recount
from ._plate_view import foot_in_view, view_angle
from ._wall_hypotheses import own_wall
from ._wall_lines import FROM_LINES
from .wall import WallParams

__all__ = ["OwnWallVote"]


class OwnWallVote:
    """One own-wall vote of ``detector`` on ``unbound``, the unbound search's result in
    ``gray``, with ``wall`` the frame's wall (or a falsy :class:`WallResult`);
    ``times`` is the frame's stage times (ms), added to in place.  :meth:`run` gives
    the result."""

    def __init__(self, detector, gray, unbound, wall, times):
        self.det, self.gray, self.unbound, self.wall, self.times = \
            detector, gray, unbound, wall, times
        self.hp = detector.hierarchy
        self.kept = []
        self.rejected = list(unbound.rejected)
        self.extra_times: dict = {}          # the failed searches' stage times
        self.n_bp = 0                        # back-projections primed on every line
        self.voted = set()                   # ids of the candidates that voted

    def run(self, max_votes: int = 3):
        """The vote over the unbound candidates, best first (at most ``max_votes`` vote;
        the rest are kept or rejected by the same rule unvoted), then the rejected
        fits' vote when nothing is kept.  Returns the result (a search on a voted
        wall, or ``unbound`` with its candidates sorted into kept and rejected)."""
        cands = sorted(self.unbound.detections, key=lambda d: -d.score)
        for i, d in enumerate(cands):
            got = self._vote(d, i < max_votes)
            if got is not None:
                return self._won(*got, self.kept + cands[i + 1:])
        if not self.kept and not self.wall:
            got = self._rejected_vote()
            if got is not None:
                got[0].counts["wall_from_rejected"] = True
                return self._won(*got, [])
        u = self.unbound
        u.detections, u.rejected = self.kept, self.rejected
        add_times(u.times_ms, self.extra_times)
        recount(u)
        return u

    # -- one candidate -------------------------------------------------------------

    def _vote(self, d, votes: bool):
        """Candidate ``d``'s vote: (found, line detector, wall) when the target is
        found again on a wall it votes for, else None with ``d`` kept or rejected."""
        own, par_got = None, None
        if votes:
            self.voted.add(id(d))
            own, wp = self._own_wall(d)
            if self.wall:
                par_got = self._on_parallel_wall(d, wp)
        # the two walls vote by the plate's score on them; alone, the frame wall's
        # yaw needs min_parallel_score (a weak fit 19 cm before a true wall of
        # confidence 0.95 on 48 held-out room images scored 0.21)
        par_score = max(x.score for x in par_got[0].detections) if par_got else -1.0
        if own:
            got = self._attempt(own)
            if got is not None:
                return self._against_parallel(got, par_got, par_score)
        if par_score >= self.hp.min_parallel_score:
            return par_got
        if par_got is not None:
            self._parallel_too_weak(par_got)
        self._sort(d, own)
        return None

    def _own_wall(self, d):
        """(the wall ``d``'s own plane primes, the wall parameters used): the wall
        detector primed with it (its tests on when ``d`` is seen edge on), or where
        that finds none, the wall the frame's horizontal lines give through it."""
        t0 = time.perf_counter()
        wp = self.det.wall_params or WallParams()
        if view_angle(self.det.camera_in_base, d.pose_base) > self.hp.max_relaxed_view_deg:
            wp = replace(wp, near_relaxed=False)
        own = own_wall(self.det._wall_frame(self.gray), self.det.camera,
                       self.det.camera_in_base, d.pose_base,
                       params=wp)
        if own:
            own.details.setdefault("from", "own wall")
        if not own:
            own = self._lines_wall(d) or own
        self._time("wall", t0)
        return own, wp

    def _on_parallel_wall(self, d, wp):
        """The search on ``d``'s wall at the frame wall's yaw (furniture stands square
        to the walls: a box's or table's edge bound as the wall is parallel to the true
        one, and the candidate's yaw from its outline is 10-25 degrees off seen square
        on at 2 m): (found, line detector, wall) or None."""
        t0 = time.perf_counter()
        par = self.det._parallel_wall(self.gray, d, self.wall, wp)
        self._time("wall", t0)
        got = self._attempt(par) if par else None
        if got is not None:
            got[0].counts["wall_yaw_from_frame"] = True
        return got

    def _against_parallel(self, got, par_got, par_score):
        """The search on the candidate's own wall (``got``) against the one at the frame
        wall's yaw (``par_got``): the plate's better score wins, the loser's record
        merged into the winner."""
        own_score = max(x.score for x in got[0].detections)
        if par_score > own_score:
            return (merge_attempt(par_got[0], got[0], (
                f"on_wall: scored {own_score:.2f} < {par_score:.2f} on its "
                "wall at the frame wall's yaw")),) + par_got[1:]
        if par_got is not None:
            merge_attempt(got[0], par_got[0], (
                f"on_wall: scored {par_score:.2f} <= {own_score:.2f} at the "
                "frame wall's yaw, on its own wall"))
        return got

    def _parallel_too_weak(self, par_got):
        """The frame wall's yaw alone held only weak fits: they are rejected, and what
        that search rejected and its time kept."""
        found = par_got[0]
        for x in found.detections:
            x.valid, x.reason = False, (
                f"on_wall: scored {x.score:.2f} < {self.hp.min_parallel_score} at the "
                "frame wall's yaw, its own wall not holding it")
        self.rejected.extend(list(found.rejected) + list(found.detections))
        add_times(self.extra_times, found.times_ms)

    def _sort(self, d, own):
        """Keep or reject candidate ``d``, not found again on any wall it voted for
        (``own``: its own wall, found or not)."""
        if own and own.details.get("from") != FROM_LINES:
            if self.det._all_sockets_seen(self.gray, d):
                # its own wall found under it and every socket seen where the fit
                # puts them: the line search missing it again (its top-down sensing,
                # a leg across the outline) does not veto the plate's own evidence
                d.reason = "kept: its own wall under it, every socket seen"
                self.kept.append(d)
                return
            d.valid, d.reason = False, "on_wall: not found again on the line of the wall " \
                                       "under it"
            self.rejected.append(d)
            return
        # a wall from lines is the candidate's own guess: not finding it again there
        # says nothing a foot-less wall would not (and where the lines are another
        # wall's, ~90 degrees off -- a corner -- the candidate stays)
        why = self.det._no_wall_under(self.gray, d, self.wall)
        if why is None:
            self.kept.append(d)
        else:
            reason = own.reason if own is not None else "not voted: vote limit"
            d.valid, d.reason = False, f"on_wall: {why} ({reason})"
            self.rejected.append(d)

    # -- nothing kept: the rejected fits vote ------------------------------------------

    def _rejected_vote(self):
        """Nothing passed, the floor out of view: a rejected fit still says where a
        plate may be -- the best of them (a faint plate's sliver or a fit its shadow
        pulled off) puts the wall the frame's horizontal lines give through it -- or,
        rejected as edge on where no lines are, a wall square on to the camera -- and
        the search on that wall's line measures the plate top-down.  At most
        ``max_rejected_votes`` walls searched; (found, line detector, wall) or None."""
        n_votes = 0
        for d in sorted(self.rejected, key=lambda d: -d.score):
            if n_votes >= self.hp.max_rejected_votes:
                break
            t0 = time.perf_counter()
            own = (None if id(d) in self.voted else self._lines_wall(d)) or \
                self.det._square_on_wall(self.unbound, d, self.wall)
            self._time("wall", t0)
            if not own:
                continue
            n_votes += 1
            got = self._attempt(own)
            if got is not None:
                return got
        return None

    # -- shared steps --------------------------------------------------------------

    def _lines_wall(self, d):
        """The wall from the frame's horizontal lines through ``d`` when there is no
        frame wall and ``d``'s foot is out of view, else None."""
        det = self.det
        if self.wall or self.hp.wall_lines is None or \
                foot_in_view(det.camera, det.camera_in_base, d.pose_base):
            return None
        return det._wall_from_lines(self.unbound, d)

    def _attempt(self, own):
        """The target searched on wall ``own``'s line (a guessed wall re-ranged):
        (found, its line detector, the wall) when found, else None with what the
        search rejected and its time kept."""
        found, on_line = self.det._search_on_wall(self.gray, own, self.times)
        self.n_bp += n_primed(on_line)
        if not found.detections:
            self.rejected.extend(found.rejected)
            add_times(self.extra_times, found.times_ms)
            return None
        found, line2, own = self.det._guessed(self.gray, self.unbound, found, on_line, own,
                                              self.times)
        if line2 is not on_line:
            self.n_bp += n_primed(line2)
        return found, line2, own

    def _won(self, found, on_line, own, others):
        """``found`` on wall ``own`` is the result: every other candidate rejected, the
        vote's record (rejected candidates, times, back-projections) merged in."""
        for other in others:
            other.valid, other.reason = False, "on_wall: not on the wall another " \
                                               "candidate found"
            self.rejected.append(other)
        found.wall, found.parent = own, "wall"
        found.counts["wall_from_target"] = True
        found.counts["fallback"] = "own wall"
        found.counts["backprojections_on_wall"] = self.n_bp
        found.counts["backprojections"] = int(self.unbound.counts.get("backprojections", 0))
        found.rejected = list(found.rejected) + self.rejected
        for src in (self.unbound.times_ms, self.extra_times):
            add_times(found.times_ms, src)
        recount(found)
        self.det.line_detector = on_line
        return found

    def _time(self, stage: str, t0: float) -> None:
        self.times[stage] = self.times.get(stage, 0.0) + (time.perf_counter() - t0) * 1e3
