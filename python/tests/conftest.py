"""Shared fixtures of the Python package's tests; measured figures (errors against
Pinocchio, step equality, closed-loop energies) are printed at the end of the run."""
import os
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools", "pinocchio"))

RESULTS: dict[str, str] = {}


def record(key: str, text: str) -> None:
    """Adds a line to the summary printed after the tests."""
    RESULTS[key] = text


@pytest.fixture(scope="session")
def root() -> str:
    return ROOT


def pytest_terminal_summary(terminalreporter):
    if RESULTS:
        terminalreporter.section("strata_control measurements")
        for key in sorted(RESULTS):
            terminalreporter.write_line(f"{key}: {RESULTS[key]}")
