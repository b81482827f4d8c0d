"""Shared fixtures of the Python tests (run against the installed `slidercrank` wheel)."""

import copy
from pathlib import Path

import pytest

import slidercrank as sc

REPO = Path(__file__).resolve().parents[2]

# The paper's Sec. 5.2 reference run: theta and omega at t = 2 s (docs/physics.md#reference-run).
THETA_END = 29.38250370
OMEGA_END = 14.37601377


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def paper_run():
    """simulate() with every default, computed once (treat as read-only)."""
    return sc.simulate()


@pytest.fixture
def paper():
    """A fresh copy of the paper's parameter dict, free to edit."""
    return copy.deepcopy(sc.paper_params())
