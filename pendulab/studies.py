"""What ``pendulab run`` does for each study kind of a scenario (``[study] kind``).

- ``time_history``: simulate on the chosen backend, write ``trajectory.nc`` (and CSV on
  request) and the Fig. 12-style plots;
- ``family``: one run per value of ``study.options.key`` (e.g. ``friction.mu``), overlaid;
- ``solenoid_force`` / ``crank_kinematics``: the actuator figures (Figs. 5 and 7).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pendulab.errors import ScenarioError
from pendulab.scenario import Scenario


def run_study(scenario: Scenario, backend: str, outdir: Path, *, csv: bool = False) -> list[Path]:
    kind = scenario.study.kind
    if kind == "time_history":
        return time_history(scenario, backend, outdir, csv=csv)
    if kind == "family":
        return family(scenario, backend, outdir)
    if kind == "solenoid_force":
        from pendulab.actuator_figures import solenoid_force_study

        return solenoid_force_study(scenario, outdir)
    if kind == "crank_kinematics":
        from pendulab.actuator_figures import crank_kinematics_study

        return crank_kinematics_study(scenario, outdir)
    raise ScenarioError(f"scenario key 'study.kind' = {kind!r}: unknown")


def time_history(scenario: Scenario, backend: str, outdir: Path, *,
                 csv: bool = False) -> list[Path]:
    import pendulab
    from pendulab.plots import trajectory_plots
    from pendulab.trajectory import write_trajectory

    ds = pendulab.simulate(scenario, backend=backend)
    paths = [write_trajectory(ds, outdir / "trajectory.nc")]
    if csv:
        paths.append(write_trajectory(ds, outdir / "trajectory.csv"))
    paths += trajectory_plots(ds, outdir)
    return paths


def family(scenario: Scenario, backend: str, outdir: Path) -> list[Path]:
    """One run per value of ``study.options.key``; overlay of ``study.options.variable``."""
    import pendulab
    from pendulab.plots import family_plot
    from pendulab.trajectory import write_trajectory

    opts = scenario.study.options
    key = opts.get("key")
    values = opts.get("values")
    if not isinstance(key, str) or not isinstance(values, list) or not values:
        raise ScenarioError(f"scenario key 'study.options' = {dict(opts)!r}: a family needs "
                            "key = '<scenario key>' and a non-empty list of values")
    labels = list(opts.get("labels", [f"{key} = {v}" for v in values]))
    variable = str(opts.get("variable", "l1"))
    runs = []
    exact = []
    for label, value in zip(labels, values):
        sc = scenario.replace(**{key: value})
        runs.append((label, pendulab.simulate(sc, backend=backend)))
        # the exact stick-slip model holds l1' at exactly 0 in a stick: mark those intervals
        exact.append(sc.friction.model == "stick_slip" and backend == "reference")
    combined = xr.concat([ds for _, ds in runs], dim="member", join="outer",
                         combine_attrs="drop_conflicts")
    combined = combined.assign_coords(member=("member", np.arange(len(runs)), {
        "long_name": f"family member: the run at the n-th value of {key} (family_labels)",
        "units": "1"}))
    combined.attrs["family_key"] = key
    combined.attrs["family_labels"] = "; ".join(labels)
    combined.attrs["member_status"] = "; ".join(ds.attrs["status"] for _, ds in runs)
    paths = [write_trajectory(combined, outdir / "family.nc")]
    paths.append(family_plot(runs, variable, outdir / f"family_{variable}.png",
                             f"{scenario.full_name}: {variable} for {key} ({backend})",
                             exact_stick=exact))
    return paths
