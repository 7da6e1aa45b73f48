"""Error types shared by every layer of bpcsp.

User mistakes (bad files, bad parameters) raise :class:`BpcspError` subclasses whose
message names the file, the field and what was expected; the CLI prints that one line
and exits with status 2.
"""

from __future__ import annotations

__all__ = ["BpcspError", "InputError", "FrameLookupError"]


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
