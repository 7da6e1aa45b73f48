"""Run many ``bpcsp`` command lines in one process (imports paid once) under limits.

    python tests/_hostile_runner.py CASES.json RESULTS.json

CASES.json: a list of ``[name, [argv...]]``.  Each case runs ``bpcsp.cli.main(argv)``
with stderr captured, a 10 s alarm and the address-space limit of the whole process
(RLIMIT_AS, set by the caller).  RESULTS.json: per case ``rc`` (``"traceback"`` when an
exception escaped main, ``"timeout"`` on the alarm), ``stderr``, ``seconds`` and the
process's peak resident memory so far (``peak_rss_mb``).
"""

from __future__ import annotations

import contextlib
import io
import json
import resource
import signal
import sys
import time
import traceback


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def main(cases_path: str, results_path: str) -> int:
    from bpcsp.cli import main as cli
    import bpcsp.detectors, bpcsp.search  # noqa: F401,E401 - imports are not the cases' time

    cases = json.load(open(cases_path))
    signal.signal(signal.SIGALRM, _alarm)
    results = {}
    for name, argv in cases:
        err, out = io.StringIO(), io.StringIO()
        t = time.perf_counter()
        signal.alarm(10)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                rc = cli(argv)
        except _Timeout:
            rc = "timeout"
        except BaseException:          # noqa: BLE001 - what escapes is the finding
            rc = "traceback"
            err.write(traceback.format_exc())
        finally:
            signal.alarm(0)
        results[name] = {"rc": rc, "stderr": err.getvalue(), "stdout": out.getvalue(),
                         "seconds": time.perf_counter() - t,
                         # the process's peak resident memory so far, MB
                         "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    json.dump(results, open(results_path, "w"), indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
