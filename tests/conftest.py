"""Shared test setup: a hypothesis profile that keeps the suite fast."""

import warnings

from hypothesis import settings

# Hypothesis imports libcst to print a failing example, and libcst's import emits a
# DeprecationWarning that pyproject's filterwarnings=error turns into an INTERNALERROR
# hiding the failure; import it here once with that warning silenced.
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    try:
        import hypothesis.extra._patching  # noqa: F401
    except ImportError:
        pass

settings.register_profile("bpcsp", max_examples=60, deadline=None)
settings.load_profile("bpcsp")


# --- the full suite: the slowest rendered sweeps run with --runslow ----------------------
# They compare a mechanism on and off over dozens of rendered rooms (each measured when
# the mechanism landed; its thresholds are written beside it). The default run keeps
# every mechanism's own rendered ground-truth test and CI inside its budget.
def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the sweeps marked slow (the full suite)")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a rendered sweep run only with --runslow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    import pytest

    skip = pytest.mark.skip(reason="slow rendered sweep: run with --runslow")
    for item in items:
        if item.get_closest_marker("slow") is not None:
            item.add_marker(skip)
