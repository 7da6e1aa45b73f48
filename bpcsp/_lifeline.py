"""Worker processes that die with their parent (standard library only: it is imported
first thing in a fresh worker, so the window before it takes effect stays short)."""

from __future__ import annotations

__all__ = ["die_with_parent"]


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: exit when the parent does, however it ends.

    SIGKILL of the parent: Linux's PR_SET_PDEATHSIG sends this worker SIGKILL; a
    watchdog thread polling ``os.getppid()`` covers other systems (and the race
    before prctl).  SIGINT from the terminal is the parent's to handle.
    """
    import os
    import signal
    import sys
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)        # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):                 # pragma: no cover
            pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch():
        import time as _time

        while True:
            _time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="bpcsp-parent-watchdog", daemon=True).start()
