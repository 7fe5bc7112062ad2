"""Shared fixtures: the repo's protocol files."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def paper_protocol_path() -> Path:
    return REPO / "protocols" / "ramella2024.yaml"


@pytest.fixture(scope="session")
def demo_protocol_path() -> Path:
    return REPO / "protocols" / "demo.yaml"
