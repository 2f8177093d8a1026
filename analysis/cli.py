"""``pendulab sweep``, ``pendulab poincare`` and ``pendulab lyapunov`` (argparse namespaces from
:mod:`pendulab.cli`), each on any backend (``--backend``) through :mod:`.system`.

``sweep`` keeps its per-point store in ``DIR/store`` outside the staged output (that is what
``--resume`` continues after a crash) and writes ``DIR/orbit_diagram.nc`` and a plot whole or
not at all once the sweep is complete.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pendulab.errors import ScenarioError

__all__ = ["sweep_cli", "poincare_cli", "lyapunov_cli", "parse_section"]

STORE = "store"


def _user_error(msg: str) -> Exception:
    from pendulab.errors import UserError

    return UserError(msg)


def _overrides(args) -> dict[str, Any]:
    from pendulab.scenario import parse_overrides

    return parse_overrides(args.set)


def _load(args):
    from pendulab.scenario import load_scenario

    return load_scenario(args.scenario, _overrides(args))


def _values(text: str | None, default, flag: str) -> list[float]:
    from .orbit_diagram import parse_values

    if text:
        try:
            return parse_values(text)
        except ValueError as exc:
            raise _user_error(str(exc).replace("--values", flag)) from None
    return [float(v) for v in np.linspace(default.start, default.stop, default.num)]


def _system(sc, backend: str):
    """The scenario's :class:`.system.RigSystem` on ``backend``; an unknown name or a
    scenario the backend refuses is a user error."""
    from pendulab.scenario import ScenarioError

    from .system import system_for

    try:
        return system_for(sc, backend)
    except ScenarioError:
        raise
    except Exception as exc:
        raise _user_error(f"--backend {backend!r}: {exc}") from None


def _common_attrs(sc, backend: str = "reference") -> dict[str, Any]:
    from .conventions import ENGINE_EXPONENT_CONVENTION, EXPONENT_CONVENTION

    return {"scenario": sc.full_name, "scenario_hash": sc.hash, "backend": backend,
            "exponent_convention": EXPONENT_CONVENTION if backend == "reference"
            else ENGINE_EXPONENT_CONVENTION,
            "friction_cable_speed": sc.friction.cable_speed,
            "friction_eps": sc.friction.eps, "rtol": sc.simulation.rtol,
            "atol": sc.simulation.atol, "lyapunov_rtol": sc.lyapunov.rtol,
            "lyapunov_atol": sc.lyapunov.atol}


def sweep_cli(args) -> int:
    """Orbit diagram (1-D) or two-parameter map with optional Lyapunov exponents."""
    from pendulab.netcdf_meta import annotate, check_metadata
    from pendulab.output import staged_output
    from pendulab.progress import enabled

    from .orbit_diagram import POINT_VARIABLES, OrbitContext, orbit_chains, orbit_point
    from .plots import orbit_diagram_plot, parameter_map_plot
    from .sweep import collect, run_sweep

    sc = _load(args)
    param = args.param or sc.sweep.parameter
    values = _values(args.values, sc.sweep.values, "--values")
    param2 = args.param2 or sc.sweep.parameter2 or None
    values2 = _values(args.values2, sc.sweep.values2, "--values2") if param2 else None
    if not values or (param2 and not values2):
        raise _user_error("the sweep has no values (--values / --values2)")
    for flag, vals in (("--values", values), ("--values2", values2 or [])):
        if len(vals) > 100_000 or not all(math.isfinite(v) for v in vals):
            raise _user_error(f"{flag}: expected at most 100000 finite values")
    for key in filter(None, (param, param2)):
        try:
            sc.replace(**{key: values[0] if key == param else values2[0]})
        except ScenarioError as exc:
            raise _user_error(f"--param {key!r}: {exc}") from None
    system = _system(sc, args.backend)
    for key, vals in ((param, values), (param2, values2 or [])):
        for v in vals if key else ():
            # a bad value (omega <= 0, a key the scenario lacks) is a ScenarioError naming it,
            # raised here before any worker starts
            system.set_parameter(key, v)
            system.period  # noqa: B018
    continuation = sc.sweep.continuation and not args.fresh
    chains = orbit_chains(param, values, continuation=continuation, param2=param2,
                          values2=values2)
    ctx = OrbitContext(
        scenario=sc,
        lyapunov=(sc.lyapunov.n_exponents if param2 is None else 1) if args.lyapunov else 0,
        lyapunov_checks=system.convergence_checks[:1], backend=args.backend)
    out = Path(args.output)
    # the manifest's context hash is ctx.content_hash: the scenario's content, not its path
    res = run_sweep(orbit_point, chains, out / STORE, context=ctx, executor=args.executor,
                    n_workers=args.workers, resume=args.resume, progress=enabled())
    ds = annotate(collect(res.store), POINT_VARIABLES)
    check_metadata(ds, "orbit_diagram.nc")
    ds.attrs.update(_common_attrs(sc, args.backend))
    ds.attrs.update({"parameter": param, "parameter2": param2 or "",
                     "continuation": "up and down, phase reset" if continuation else "fresh",
                     "periods": sc.sweep.periods, "record_from": sc.sweep.record_from,
                     "elapsed_s": res.elapsed_s, "points_computed": len(res.computed)})
    with staged_output(out, keep=(STORE,)) as stage:
        ds.to_netcdf(stage / "orbit_diagram.nc", engine="h5netcdf")
        if param2:
            parameter_map_plot(ds, stage / "parameter_map.png", param=param, param2=param2,
                               title=sc.full_name)
        else:
            orbit_diagram_plot(ds, stage / "orbit_diagram.png", param=param,
                               title=f"{sc.full_name}: {sc.sweep.periods} periods, recorded "
                                     f"from {sc.sweep.record_from}")
    return 0


def parse_section(text: str):
    """``"stroboscopic"`` -> None; ``"VAR=VALUE"`` (optionally ``+``/``-`` suffix for the sense
    of crossing, default ``+``) -> a :class:`.poincare.Hyperplane` on that state variable."""
    from .poincare import STATE_NAMES, Hyperplane

    if text == "stroboscopic":
        return None
    direction = 1
    if text.endswith(("+", "-")):
        direction = 1 if text[-1] == "+" else -1
        text = text[:-1]
    name, sep, value = text.partition("=")
    if not sep or name.strip() not in STATE_NAMES:
        raise _user_error(f"--section {text!r}: expected 'stroboscopic' or VAR=VALUE with VAR "
                          f"in {', '.join(STATE_NAMES)}")
    try:
        v = float(value)
    except ValueError:
        raise _user_error(f"--section {text!r}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise _user_error(f"--section {text!r}: {value!r} is not a finite number")
    return Hyperplane.coordinate(name.strip(), v, direction)


def poincare_cli(args) -> int:
    """Stroboscopic or hyperplane section over the recorded periods, with the phase plane, on
    any backend (:mod:`.system`)."""
    import xarray as xr

    from pendulab.output import staged_output
    from pendulab.progress import bar

    from .orbit_diagram import period_features
    from .periods import detect_period
    from .plots import section_figure

    sc = _load(args)
    section = parse_section(args.section)
    system = _system(sc, args.backend)
    T = system.period
    t_rec, t_end = sc.sweep.record_from * T, sc.sweep.periods * T
    # the section's orbit, then (stroboscopic) the sampled orbit: one bar over both runs
    with bar(2 * t_end if section is None else t_end, f"poincare {sc.full_name}") as pb:
        orbit = system.section(section, t_end=t_end, t_record=t_rec,
                               dt_output=min(sc.simulation.dt_output, T / 50))
        pb.update(t_end)
        if section is None:
            system.reinit()
            strob = system.orbit(sc.sweep.periods, sc.sweep.record_from)
            pb.update(t_end)
    if section is None:
        t_pts, pts, status = strob.t, strob.y, strob.status
        label = "stroboscopic"
    else:
        t_pts, pts, status = orbit.t, orbit.points, orbit.status
        label = args.section
    period = detect_period(period_features(pts)) if pts.shape[0] >= 4 else -1
    from pendulab.netcdf_meta import check_metadata
    from pendulab.trajectory import COORDINATES, RATES

    names = [*COORDINATES, *RATES]
    units = STATE_UNITS
    ds = xr.Dataset(
        {"section_t": (("crossing",), t_pts, {"long_name": f"time of each {label} section "
                                                            "point", "units": "s"}),
         "section_state": (("crossing", "state_var"), pts,
                           {"long_name": "state at each section point (per state_var)",
                            "units": units}),
         "orbit_t": (("sample",), orbit.t_orbit, {"long_name": "time of the orbit samples",
                                                  "units": "s"}),
         "orbit_state": (("sample", "state_var"), orbit.y_orbit,
                         {"long_name": "state along the recorded orbit (per state_var)",
                          "units": units})},
        coords={"state_var": ("state_var", names, {"long_name": "state variable",
                                                   "units": "1"})},
        attrs={**_common_attrs(sc, args.backend), "section": label, "status": status,
               "detected_period": int(period), "t_record": t_rec, "t_end": t_end})
    check_metadata(ds, "poincare.nc")
    with staged_output(Path(args.output)) as stage:
        ds.to_netcdf(stage / "poincare.nc", engine="h5netcdf")
        section_figure(pts, orbit.y_orbit, stage / "poincare.png", section_label=label,
                       title=f"{sc.full_name} ({args.backend}): omega = "
                             f"{sc.excitation.omega:g} rad/s, t = {t_rec:.2f} ... "
                             f"{t_end:.2f} s, period {period}")
    return 0


def lyapunov_cli(args) -> int:
    """Full spectrum from the scenario's initial state on any backend (:mod:`.system`):
    transient ``lyapunov.transient``, then the recorded window ``(sweep.periods -
    sweep.record_from) T``; ``--check-convergence`` adds the backend's reruns (reference: a 10x
    tighter tolerance and a 10x wider regularisation; engines: a 10x larger difference
    step of the finite-difference tangents)."""
    import xarray as xr

    from pendulab.output import staged_output
    from pendulab.progress import bar

    from .plots import lyapunov_plot

    sc = _load(args)
    system = _system(sc, args.backend)
    window = (sc.sweep.periods - sc.sweep.record_from) * system.period
    checks = system.convergence_checks if args.check_convergence else ()
    # one bar over the averaged windows of the base run and its convergence reruns
    with bar(window * (1 + len(checks)), f"lyapunov {sc.full_name}") as pb:
        chk = system.spectrum(checks=checks, t_total=window)
        pb.update(window * (1 + len(checks)))
    b = chk.base
    if b.spectrum is None:
        raise _user_error(f"the orbit ended before the window was averaged: {b.status}")
    k = b.exponents.size
    flagged = chk.flagged if checks else np.zeros(k, bool)
    per_s = "1/s"
    data = {
        "exponents": (("exponent",), b.exponents,
                      {"long_name": "Lyapunov exponents, largest first", "units": per_s}),
        "error": (("exponent",), b.error,
                  {"long_name": "error estimate of each exponent", "units": per_s}),
        "running": (("time", "exponent"), b.spectrum.running,
                    {"long_name": "running estimate of each exponent", "units": per_s}),
        "flagged": (("exponent",), flagged.astype(np.int8),
                    {"long_name": "exponent moved by more than its error under the "
                                  "convergence reruns (1: flagged)", "units": "1"}),
        "delta": (("exponent",), chk.delta if checks else np.zeros(k),
                  {"long_name": "largest change of each exponent under the reruns",
                   "units": per_s}),
    }
    for name, res in chk.checks.items():
        data[f"exponents_{name}"] = (("exponent",), res.exponents,
                                     {"long_name": f"exponents of the rerun '{name}'",
                                      "units": per_s})
        data[f"error_{name}"] = (("exponent",), res.error,
                                 {"long_name": f"error of the rerun '{name}'",
                                  "units": per_s})
    kd = chk.kaplan_yorke
    attrs = {**_common_attrs(sc, args.backend), "kaplan_yorke": kd if math.isfinite(kd) else -1.0,
             "sum": b.spectrum.sum, "trace_average": b.trace_average,
             "t_start": b.t_start, "t_total": b.t_total, "dt": b.spectrum.dt,
             "checks": ",".join(checks) or "none", "converged": int(chk.converged),
             "wall_s": b.wall_s}
    unsettled = unconverged_exponents(b.exponents, b.error)
    attrs["unconverged_exponents"] = ",".join(str(i + 1) for i in unsettled) or "none"
    ds = xr.Dataset(data, coords={
        "time": ("time", b.spectrum.times + b.t_start,
                 {"long_name": "time (end of each averaging step)", "units": "s"}),
        "exponent": ("exponent", np.arange(1, k + 1),
                     {"long_name": "exponent index, 1 the largest", "units": "1"})},
        attrs=attrs)
    from pendulab.netcdf_meta import check_metadata

    check_metadata(ds, "lyapunov.nc")
    with staged_output(Path(args.output)) as stage:
        ds.to_netcdf(stage / "lyapunov.nc", engine="h5netcdf")
        lyapunov_plot(b.spectrum.times, b.spectrum.running, stage / "lyapunov.png",
                      exponents=b.exponents, error=b.error, flagged=flagged,
                      title=f"{sc.full_name} ({args.backend}): D_KY = {kd:.3f}, "
                            f"sum = {b.spectrum.sum:+.5f}, <tr J> = {b.trace_average:+.5f} 1/s")
        (stage / "lyapunov.json").write_text(json.dumps({
            "exponents": b.exponents.tolist(), "error": b.error.tolist(),
            "flagged": flagged.tolist(), "kaplan_yorke": kd, "sum": b.spectrum.sum,
            "trace_average": b.trace_average, "convention": b.convention,
            "unconverged_exponents": [int(i + 1) for i in unsettled],
            **{f"exponents_{n}": r.exponents.tolist() for n, r in chk.checks.items()}},
            indent=1))
    for i in range(k):
        print(f"lambda_{i + 1} = {b.exponents[i]:+.5f} +- {b.error[i]:.5f} 1/s"
              + ("  FLAGGED (not converged)" if flagged[i] else ""))
    print(f"D_KY = {kd:.3f}; sum = {b.spectrum.sum:+.6f}, <tr J> = {b.trace_average:+.6f} 1/s")
    if unsettled.size:
        names = ", ".join(f"lambda_{i + 1}" for i in unsettled)
        print(f"warning: {names}: the error exceeds the value; the averaging window "
              f"({window:.1f} s) is too short for converged exponents, and D_KY = {kd:.3f} is "
              "not reliable (lengthen sweep.periods - sweep.record_from)", file=sys.stderr)
    return 0


#: the units of the state vector [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (per state_var)
STATE_UNITS = "m, m, rad, rad, m/s, m/s, rad/s, rad/s"


def unconverged_exponents(exponents: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Indices of the exponents (1/s) whose error estimate (1/s) exceeds their magnitude."""
    return np.flatnonzero(np.asarray(error) > np.abs(np.asarray(exponents)))
