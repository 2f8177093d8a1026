"""The numbers a bundled scenario's header states are the ones the scenario produces."""

from __future__ import annotations

import re
from importlib import resources

import numpy as np

import pendulab


def _header(name: str) -> str:
    text = resources.files("pendulab.scenarios").joinpath(f"{name}.toml").read_text()
    return " ".join(line.lstrip("# ") for line in text.splitlines() if line.startswith("#"))


def _decimals(number: str) -> int:
    return len(number.split(".")[1]) if "." in number else 0


def test_slack_cable_header_states_the_bilateral_tension_it_produces():
    claim = re.search(r"first goes negative at t = ([0-9.]+) s and reaches its minimum of "
                      r"(-[0-9.]+) N", _header("slack_cable"))
    assert claim, "the header no longer states the bilateral tension's sign change"
    t_text, T_text = claim.groups()
    sc = pendulab.load_scenario("slack_cable", overrides={"rig.cable": "bilateral"})
    # a 10 us grid where the tension turns negative, so that the grid cannot move the
    # printed digits (the header prints ms and 10 mN)
    t_eval = np.concatenate([np.arange(0.0, 9.9, 0.01), np.arange(9.9, 10.1, 1e-5),
                             np.arange(10.1, sc.simulation.t_end, 0.01)])
    ds = pendulab.simulate(sc, t_eval=t_eval)
    assert ds.attrs["status"] == "completed"
    t, T = ds["time"].values, ds["tension"].values
    first_negative = float(t[np.argmax(T < 0.0)])
    assert round(first_negative, _decimals(t_text)) == float(t_text)
    assert round(float(T.min()), _decimals(T_text)) == float(T_text)
