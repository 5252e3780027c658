"""Closed-loop simulation of a scenario (`simulate`) and its result (`SimResult`)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ._native import Scenario, simulate_native


@dataclass
class SimResult:
    """One run: ``log`` maps each column of ``log.csv`` (``t``, ``kinetic``, ``total``,
    ``level_1`` …, ``q_1`` …, ``tau_1`` … — see docs/scenario-format.md) to a 1-D array;
    ``data`` is the whole table (rows × columns, in the order of ``columns``);
    ``summary`` is ``summary.json`` as a dict."""

    controller: str
    mode: str
    columns: list[str]
    data: np.ndarray
    summary: dict
    log: dict[str, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.log = {c: self.data[:, j] for j, c in enumerate(self.columns)}

    def __getitem__(self, column: str) -> np.ndarray:
        return self.log[column]


def simulate(scenario: Scenario | str, controller: str = "local",
             mode: str | None = None) -> SimResult:
    """Runs ``scenario`` (a `Scenario`, a file path or an embedded name) with one
    controller ("classical", "local" or "global") in ``mode`` ("continuous" or
    "sampled"; default: the scenario's). The GIL is released while it runs."""
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(str(scenario))
    columns, data, summary = simulate_native(scenario, controller, mode)
    summary = json.loads(summary)
    return SimResult(controller=controller, mode=summary.get("mode", mode or scenario.mode),
                     columns=list(columns), data=data, summary=summary)
