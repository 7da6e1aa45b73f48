"""``bpcsp track``: walls and objects through a bag, a video or a stamped manifest."""

from __future__ import annotations

from ..stream._cli import add_track_parser, cmd_track

__all__ = ["register", "run"]


def register(subparsers):
    """Add ``track`` to an argparse subparsers object."""
    return add_track_parser(subparsers)


def run(args) -> int:
    return cmd_track(args)
