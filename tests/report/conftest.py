"""Fixtures of the report's tests: the hand-made run folder of ``report_run`` (tests/helpers)."""

from __future__ import annotations

import pytest
from report_run import Run, build_run


@pytest.fixture
def make_run(tmp_path):
    def make(**kwargs) -> Run:
        return build_run(tmp_path, **kwargs)

    return make
