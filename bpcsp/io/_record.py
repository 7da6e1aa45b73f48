"""The detection record (DESIGN.md section 6): one schema for every command."""

from __future__ import annotations

__all__ = ["output_line"]


def output_line(image_name: str, result, *, timing: dict | None = None) -> dict:
    """A detect/batch output record (DESIGN.md section 6)."""
    t = dict(result.times_ms)
    if timing:
        t.update(timing)
    t["total"] = sum(v for k, v in t.items() if k != "total")
    return {"image": image_name, "detections": [d.to_dict() for d in result.detections],
            "timing_ms": {k: round(float(v), 3) for k, v in t.items()}}
