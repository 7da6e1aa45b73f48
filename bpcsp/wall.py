"""``python -m bpcsp.wall --measure DIR``: the wall detector's accuracy on a data set.

A shim kept until the CLI has a subcommand for it: the detector lives in
:mod:`bpcsp.detectors.wall`, the evaluation in :mod:`bpcsp.evaluate._wall_measure`.
"""

import sys

from .detectors.wall import *  # noqa: F401,F403
from .detectors.wall import __all__  # noqa: F401

if __name__ == "__main__":  # pragma: no cover
    from .evaluate._wall_measure import main

    sys.exit(main())
