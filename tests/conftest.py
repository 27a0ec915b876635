"""Hypothesis profiles for the property tests (selected by ``HYPOTHESIS_PROFILE``).

``ci`` (the default) runs a fixed, derandomized budget: the same few hundred examples on every
run, so CI is reproducible and stays within its time. ``long`` is the documented long run
(``HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py tests/test_fuzz_config.py``):
many more examples, random seeds, hours rather than seconds.

Each property test sets its own share of the budget (``max_examples``), multiplied by 100 under
the ``long`` profile; ``deadline`` and ``derandomize`` come from the profile.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_COMMON = dict(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)

settings.register_profile("ci", max_examples=50, derandomize=True, database=None, **_COMMON)
settings.register_profile("long", max_examples=5000, derandomize=False, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
