"""Error types shared by every layer of bpcsp.

User mistakes (bad files, bad parameters) raise :class:`BpcspError` subclasses whose
message names the file, the field and what was expected; the CLI prints that one line
and exits with status 2.
"""

from __future__ import annotations

__all__ = ["BpcspError", "InputError", "FrameLookupError", "require_number"]


class BpcspError(Exception):
    """Base of every error bpcsp raises for a user mistake."""


class InputError(BpcspError, ValueError):
    """A file, field or parameter holds something other than what was expected."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        where = ""
        if source:
            where += f"{source}: "
        if field:
            where += f"{field}: "
        super().__init__(where + message)
        self.source = source
        self.field = field


class FrameLookupError(BpcspError, LookupError):
    """A frame is unknown, or two frames are not connected in the FrameTree."""


def require_number(value, field: str, *, allow_zero: bool = False) -> None:
    """Raise :class:`InputError` naming ``field`` unless ``value`` is a finite real
    number (not a bool) above 0 (at least 0 with ``allow_zero``): the check every
    parameter dataclass makes of its numeric fields."""
    import math
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value):
        raise InputError(f"expected a number, got {value!r}", field=field)
    if value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InputError(f"expected a {kind} number, got {value!r}", field=field)
