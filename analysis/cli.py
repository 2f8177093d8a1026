"""``pendulab sweep``, ``pendulab poincare`` and ``pendulab lyapunov`` (argparse namespaces from
:mod:`pendulab.cli`).

``sweep`` keeps its per-point store in ``DIR/store`` outside the staged output (that is what
``--resume`` continues after a crash) and writes ``DIR/orbit_diagram.nc`` and a plot whole or
not at all once the sweep is complete.
"""

from __future__ import annotations

import json
import math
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


def _common_attrs(sc) -> dict[str, Any]:
    from .rig_lyapunov import EXPONENT_CONVENTION

    return {"scenario": sc.full_name, "scenario_hash": sc.hash,
            "exponent_convention": EXPONENT_CONVENTION,
            "friction_cable_speed": sc.friction.cable_speed,
            "friction_eps": sc.friction.eps, "rtol": sc.simulation.rtol,
            "atol": sc.simulation.atol, "lyapunov_rtol": sc.lyapunov.rtol,
            "lyapunov_atol": sc.lyapunov.atol}


def sweep_cli(args) -> int:
    """Orbit diagram (1-D) or two-parameter map with optional Lyapunov exponents."""
    from pendulab.output import staged_output
    from pendulab.progress import enabled

    from .orbit_diagram import OrbitContext, orbit_chains, orbit_point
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
    if args.lyapunov and args.backend != "reference":
        raise _user_error(f"--lyapunov needs --backend reference (got {args.backend!r})")
    if args.backend != "reference":
        from pendulab.registry import get_backend

        get_backend(args.backend)  # an unknown name is a ScenarioError naming it
    continuation = sc.sweep.continuation and not args.fresh
    chains = orbit_chains(param, values, continuation=continuation, param2=param2,
                          values2=values2)
    ctx = OrbitContext(
        scenario=sc,
        lyapunov=(sc.lyapunov.n_exponents if param2 is None else 1) if args.lyapunov else 0,
        backend=args.backend)
    out = Path(args.output)
    # the manifest's context hash is ctx.content_hash: the scenario's content, not its path
    res = run_sweep(orbit_point, chains, out / STORE, context=ctx, executor=args.executor,
                    n_workers=args.workers, resume=args.resume, progress=enabled())
    ds = collect(res.store)
    ds.attrs.update(_common_attrs(sc))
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
    print(out / "orbit_diagram.nc")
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
    """Stroboscopic or hyperplane section over the recorded periods, with the phase plane."""
    import xarray as xr

    from pendulab.output import staged_output

    from .orbit_diagram import period_features
    from .periods import detect_period
    from .plots import section_figure
    from .stroboscopic import forcing_period, poincare_section, stroboscopic_map

    sc = _load(args)
    section = parse_section(args.section)
    T = forcing_period(sc)
    t_rec, t_end = sc.sweep.record_from * T, sc.sweep.periods * T
    orbit = poincare_section(sc, section or _dummy_section(), t_end=t_end, t_record=t_rec,
                             dt_output=min(sc.simulation.dt_output, T / 50))
    if section is None:
        strob = stroboscopic_map(sc)
        t_pts, pts, status = strob.t, strob.y, strob.status
        label = "stroboscopic"
    else:
        t_pts, pts, status = orbit.t, orbit.points, orbit.status
        label = args.section
    period = detect_period(period_features(pts)) if pts.shape[0] >= 4 else -1
    from pendulab.trajectory import COORDINATES, RATES

    names = [*COORDINATES, *RATES]
    ds = xr.Dataset(
        {"section_t": (("crossing",), t_pts),
         "section_state": (("crossing", "state_var"), pts),
         "orbit_t": (("sample",), orbit.t_orbit),
         "orbit_state": (("sample", "state_var"), orbit.y_orbit)},
        coords={"state_var": names},
        attrs={**_common_attrs(sc), "section": label, "status": status,
               "detected_period": int(period), "t_record": t_rec, "t_end": t_end})
    with staged_output(Path(args.output)) as stage:
        ds.to_netcdf(stage / "poincare.nc", engine="h5netcdf")
        section_figure(pts, orbit.y_orbit, stage / "poincare.png", section_label=label,
                       title=f"{sc.full_name}: omega = {sc.excitation.omega:g} rad/s, "
                             f"t = {t_rec:.2f} ... {t_end:.2f} s, period {period}")
    print(Path(args.output) / "poincare.nc")
    return 0


def _dummy_section():
    from .poincare import Hyperplane

    # The phase plane needs an integration anyway; a section through phi1 = 0 costs nothing.
    return Hyperplane.coordinate("phi1", 0.0, 1)


def lyapunov_cli(args) -> int:
    """Full spectrum from the scenario's initial state: transient ``lyapunov.transient``, then
    the recorded window ``(sweep.periods - sweep.record_from) T``; ``--check-convergence`` adds
    reruns at a 10x tighter tolerance and a 10x wider regularisation."""
    import xarray as xr

    from pendulab.output import staged_output

    from .plots import lyapunov_plot
    from .rig_lyapunov import checked_spectrum
    from .stroboscopic import forcing_period

    sc = _load(args)
    T = forcing_period(sc)
    window = (sc.sweep.periods - sc.sweep.record_from) * T
    checks = ("tolerance", "regularization") if args.check_convergence else ()
    chk = checked_spectrum(sc, checks=checks, t_total=window)
    b = chk.base
    if b.spectrum is None:
        raise _user_error(f"the orbit ended before the window was averaged: {b.status}")
    k = b.exponents.size
    flagged = chk.flagged if checks else np.zeros(k, bool)
    data = {
        "exponents": (("exponent",), b.exponents), "error": (("exponent",), b.error),
        "running": (("time", "exponent"), b.spectrum.running),
        "flagged": (("exponent",), flagged.astype(np.int8)),
        "delta": (("exponent",), chk.delta if checks else np.zeros(k)),
    }
    for name, res in chk.checks.items():
        data[f"exponents_{name}"] = (("exponent",), res.exponents)
        data[f"error_{name}"] = (("exponent",), res.error)
    kd = chk.kaplan_yorke
    attrs = {**_common_attrs(sc), "kaplan_yorke": kd if math.isfinite(kd) else -1.0,
             "sum": b.spectrum.sum, "trace_average": b.trace_average,
             "t_start": b.t_start, "t_total": b.t_total, "dt": b.spectrum.dt,
             "checks": ",".join(checks) or "none", "converged": int(chk.converged),
             "wall_s": b.wall_s}
    ds = xr.Dataset(data, coords={"time": b.spectrum.times + b.t_start,
                                  "exponent": np.arange(1, k + 1)}, attrs=attrs)
    with staged_output(Path(args.output)) as stage:
        ds.to_netcdf(stage / "lyapunov.nc", engine="h5netcdf")
        lyapunov_plot(b.spectrum.times, b.spectrum.running, stage / "lyapunov.png",
                      exponents=b.exponents, error=b.error, flagged=flagged,
                      title=f"{sc.full_name}: D_KY = {kd:.3f}, sum = {b.spectrum.sum:+.5f}, "
                            f"<tr J> = {b.trace_average:+.5f} 1/s")
        (stage / "lyapunov.json").write_text(json.dumps({
            "exponents": b.exponents.tolist(), "error": b.error.tolist(),
            "flagged": flagged.tolist(), "kaplan_yorke": kd, "sum": b.spectrum.sum,
            "trace_average": b.trace_average, "convention": b.convention,
            **{f"exponents_{n}": r.exponents.tolist() for n, r in chk.checks.items()}},
            indent=1))
    for i in range(k):
        print(f"lambda_{i + 1} = {b.exponents[i]:+.5f} +- {b.error[i]:.5f} 1/s"
              + ("  FLAGGED (not converged)" if flagged[i] else ""))
    print(f"D_KY = {kd:.3f}; sum = {b.spectrum.sum:+.6f}, <tr J> = {b.trace_average:+.6f} 1/s")
    return 0
