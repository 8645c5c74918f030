"""Shared fixtures for the workcell tests (Drake objects are built once per session)."""

from __future__ import annotations

import pytest

from foon_drake.workcell.layout import Workcell, load_layout


@pytest.fixture(scope="session")
def layout() -> Workcell:
    return load_layout()
