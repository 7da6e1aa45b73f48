"""Keep freed frame-sized buffers in the process instead of returning them to the OS
(standard library only; glibc's ``mallopt``).

A frame's pipeline allocates and frees dozens of arrays of 0.3-2.5 MB (blurs, Sobel
outputs, 2-channel gradients, remap maps).  glibc serves blocks that large with
``mmap`` and returns them with ``munmap`` (or trims the heap's top), so the next frame's
arrays are fresh pages: every 4 KB page is a page fault and a zero fill.  On the bench's
machine (a VM) that was 460-810 minor faults per frame of the default method and
1-2 ms of its time (the cv2.merge of a fresh 2.4 MB gradient cost 0.5 ms there against
0.17 ms in a warm loop).  With the mmap threshold raised to 32 MB and the trim threshold
to 256 MB the blocks stay in the heap and are reused: about 100 faults per frame.  The
price is memory the process keeps after its peak (a few tens of MB here).

Called by the command line (:func:`bpcsp.cli.main`) and its batch workers, not on
``import bpcsp``: a library must not change its host's allocator.  ``BPCSP_MALLOC=0``
turns it off.
"""

from __future__ import annotations

import os
import sys

__all__ = ["keep_freed_memory"]

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_DONE: list = []


def keep_freed_memory(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20
                      ) -> bool:
    """Raise glibc's mmap and trim thresholds once per process; True when applied
    (False elsewhere than glibc Linux, or with ``BPCSP_MALLOC=0``)."""
    if _DONE:
        return _DONE[0]
    ok = False
    if sys.platform.startswith("linux") and os.environ.get("BPCSP_MALLOC", "1") != "0":
        try:
            import ctypes

            libc = ctypes.CDLL(None)
            ok = bool(libc.mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold))) and \
                bool(libc.mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)))
        except (OSError, AttributeError):                 # pragma: no cover - not glibc
            ok = False
    _DONE.append(ok)
    return ok
