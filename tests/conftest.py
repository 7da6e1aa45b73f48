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
