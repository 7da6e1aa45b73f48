"""Verdicts in doubt: a soft occlusion verdict and no wall between two (rooms6).

A hard threshold that decides between walls makes the bound wall chaotic: on
``room-clutter_a45_d1.50_r00`` a camera pose 0.05 mm higher turned a candidate's
anisotropy from 1.51 (rejected) into 1.49 (bound) and the bound wall moved 3 cm.
:func:`._wall_evidence.assess` now returns ``soft`` in [0, 1] (1 clear of the bands
around its thresholds, falling linearly to 0 across them, see
:class:`._wall_evidence.EvidenceParams`) and ``soft_quality`` (the same past the
thresholds only); :func:`discount` multiplies a kept candidate's evidence by the first
and its quality by the second, so a candidate near the threshold ranks as one in doubt
instead of either passing untouched or vanishing, and one below the threshold binds as
confidently as before.

Discounting alone moves the flip, it does not remove it: where two hypotheses' evidence
is within the discount of each other (there, 1.28 m against 1.25 m, 2 % apart) the
ranking still turns on the threshold.  :func:`ranking_in_doubt` names that case: a
hypothesis ranked below the best only by its discount (its full evidence above the
best's), not a near-duplicate of it -- then no wall is bound and the hypotheses go to the
search, whose target votes (``EvidenceParams.doubt_binds_none``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["discount", "ranking_in_doubt"]


def discount(c: dict, ev: dict) -> None:
    """Multiply candidate ``c``'s ``evidence`` by its occlusion verdict's ``soft``
    confidence and its ``quality`` by ``soft_quality`` (the fall past the threshold
    only; once; recorded as ``terms["occlusion_soft"]``), in place."""
    s = float(ev.get("soft", 1.0))
    if c.get("occlusion_soft") is not None:
        return
    c["occlusion_soft"] = s
    c["evidence_full"] = float(c["evidence"])
    c["occlusion_quality"] = float(ev.get("soft_quality", s))
    if "terms" in c:
        c["terms"]["occlusion_soft"] = s
    if s < 1.0:
        c["evidence"] = float(c["evidence"] * s)
        c["quality"] = float(c["quality"] * float(ev.get("soft_quality", s)))


def ranking_in_doubt(scored: list, dup_m: float = 0.01, dup_deg: float = 0.5):
    """Why the ranking of ``scored`` (best first) is in doubt, or None: the best's own
    occlusion verdict past its threshold (the hard cut rejected it: a hypothesis, not a
    wall to bind), or a hypothesis ranked below the best only because its occlusion
    verdict was discounted (its full evidence above the best's), more than ``dup_m`` /
    ``dup_deg`` from the best."""
    best = scored[0]
    if best.get("occlusion_quality", 1.0) < 1.0:
        # past a threshold the hard cut rejected it: kept as a hypothesis, never bound
        return ("no floor–wall boundary candidate is clearly a wall (the best's occlusion "
                f"verdict is past its threshold, confidence {best['occlusion_soft']:.2f}: "
                "in doubt, none bound)")
    for c in scored[1:]:
        if c.get("occlusion_soft", 1.0) >= 1.0 or \
                not c.get("evidence_full", 0.0) > best["evidence"]:
            continue
        turn = abs(np.degrees(np.angle(np.exp(1j * (c["phi"] - best["phi"])))))
        if abs(c["rho"] - best["rho"]) <= dup_m and turn <= dup_deg:
            continue
        return ("no floor–wall boundary candidate is clearly a wall (a line "
                f"{c['rho'] - best['rho']:+.2f} m from the best, turned {turn:.1f}°, has "
                f"more evidence ({c['evidence_full'] / best['evidence']:.2f} of the best's) "
                f"but its occlusion verdict is in doubt (confidence "
                f"{c['occlusion_soft']:.2f}): the two in doubt, none bound)")
    return None
