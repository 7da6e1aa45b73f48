"""Verdicts in doubt: a soft occlusion verdict and no wall between two (rooms6).

A hard threshold that decides between walls makes the bound wall chaotic: on
``room-clutter_a45_d1.50_r00`` a camera pose 0.05 mm higher turned a candidate's
anisotropy from 1.51 (rejected) into 1.49 (bound) and the bound wall moved 3 cm.
:func:`._wall_evidence.assess` now returns ``soft`` in [0, 1] (1 clear of the bands
around its thresholds, falling linearly to 0 across them, see
:class:`._wall_evidence.EvidenceParams`); :func:`discount` multiplies a kept
candidate's evidence and quality by it, so a candidate near the threshold ranks and
scores as one in doubt instead of either passing untouched or vanishing.
"""

from __future__ import annotations

__all__ = ["discount"]


def discount(c: dict, ev: dict) -> None:
    """Multiply candidate ``c``'s ``evidence`` and ``quality`` by its occlusion verdict's
    ``soft`` confidence (once; recorded as ``terms["occlusion_soft"]``), in place."""
    s = float(ev.get("soft", 1.0))
    if c.get("occlusion_soft") is not None:
        return
    c["occlusion_soft"] = s
    if "terms" in c:
        c["terms"]["occlusion_soft"] = s
    if s < 1.0:
        c["evidence"] = float(c["evidence"] * s)
        c["quality"] = float(c["quality"] * s)
