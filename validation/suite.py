"""The validation run: every requested backend on every requested scenario or study, against
the reference, collected in one :class:`ValidationResults` (what the table, the regression
gate and the report read).

Entries of a run are scenario names (``engine_agreement:quick``) or studies of a scenario:
``convergence:<scenario>`` (timestep refinement, :mod:`.convergence`), ``orbit:<scenario>``
(every backend's orbit diagram with continuation against the reference's, at the size of an
:mod:`.orbit_presets` preset: ``ci`` by default, ``standard`` with ``full=True``;
:mod:`.bifurcation`) and ``continuation:<scenario>`` (where each engine loses the period-1
orbit's stability, and its multipliers, :mod:`.continuation_agreement`). The orbit diagrams
run as sweeps (:mod:`pendulab.analysis.sweep`) as :class:`OrbitExecution` says: on which
executor, with how many workers, into which store folder, and whether to resume it.

The truth is the reference backend on the scenario as written. Each engine runs at its
``ACCURATE_OPTIONS`` (a class attribute of the registered backend), then the user's ``--set``
overrides on top.
Overrides of how a backend integrates (``backends.*``, ``simulation.rtol``, ``.atol``,
``.integrator``, ``.max_steps``) apply to the runs under test only, never to the truth: that is
how ``--set simulation.rtol=1e-3`` makes the reference row worse, or
``--set backends.mujoco.timestep=1e-3`` the MuJoCo rows. Every other override (physics) applies
to the truth too.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from pendulab.scenario import ScenarioError
from pendulab.validation.bifurcation import OrbitComparison
from pendulab.validation.convergence import ConvergenceStudy
from pendulab.validation.horizon import Horizon
from pendulab.validation.orbit_presets import CI, STANDARD, OrbitSettings
from pendulab.validation.settings import validation_overrides

__all__ = ["QUICK_SET", "FULL_SET", "BackendRun", "OrbitExecution",
           "ScenarioResult", "ValidationResults", "run_validation", "resolve_backends",
           "split_overrides"]

# The CI set: every agreement variant, the slack case, one refinement study, the ci orbit
# comparison. Measured with all four backends on 2 shared, loaded cores: the time histories
# ~40 s, refinement ~5 s; the orbit comparison (every engine, ci preset: 560 simulated s of
# engine time) 455 s at load 8-10, where the single-engine toy it replaced (470 simulated s)
# took 150-230 s at a lighter load.
QUICK_SET = (
    "engine_agreement:quick",
    "engine_agreement",
    "engine_agreement:friction_solenoid",
    "engine_agreement:crank",
    "slack_cable",
    "convergence:engine_agreement:quick",
    "orbit:engine_agreement",
    "continuation:fig09_bifurcation",
)
FULL_SET = (*QUICK_SET[:-3], "convergence:engine_agreement", "orbit:engine_agreement",
            "continuation:fig09_bifurcation")
TEST_ONLY_PREFIXES = ("backends.",)
TEST_ONLY_KEYS = frozenset({"simulation.rtol", "simulation.atol", "simulation.integrator",
                            "simulation.max_steps"})


@dataclass(frozen=True)
class OrbitExecution:
    """How the orbit diagrams run: ``executor`` ("local", "serial", "dask://HOST:PORT" or a
    ``distributed.Client``), ``workers`` (local processes; None: ``default_workers()``),
    ``store_root`` (folder of the per-point stores; None: temporary stores) and ``resume``
    (continue stored diagrams of the same request instead of recomputing them)."""

    executor: Any = "local"
    workers: int | None = None
    store_root: str | None = None
    resume: bool = False


@dataclass
class BackendRun:
    """One backend on one scenario: its Trajectory (None if it did not run), metrics, note."""

    backend: str
    scenario: str
    traj: Any
    metrics: dict[str, float]
    note: str = ""


@dataclass
class ScenarioResult:
    name: str
    scenario: Any
    horizon: Horizon
    ref: Any
    runs: dict[str, BackendRun] = field(default_factory=dict)


@dataclass
class ValidationResults:
    """Everything a validation run measured (see the module docstring)."""

    backends: list[str]
    skipped: dict[str, str]
    overrides: dict[str, Any]
    full: bool
    scenarios: list[ScenarioResult] = field(default_factory=list)
    convergence: list[ConvergenceStudy] = field(default_factory=list)
    orbits: list[OrbitComparison] = field(default_factory=list)
    continuation: list = field(default_factory=list)  # ContinuationComparison
    capabilities: dict[str, tuple[frozenset, str]] = field(default_factory=dict)
    wall_time: float = 0.0
    entry_times: dict[str, float] = field(default_factory=dict)

    def measured(self) -> dict[tuple[str, str], dict[str, float]]:
        """{(backend, entry name): metrics}: what the gate checks."""
        out: dict[tuple[str, str], dict[str, float]] = {}
        for sr in self.scenarios:
            for b, run in sr.runs.items():
                out[(b, sr.name)] = run.metrics
        for st in self.convergence:
            if st.points:
                out[(st.backend, f"convergence:{st.scenario}")] = st.metrics()
        for oc in self.orbits:
            out[(oc.backend, f"orbit:{oc.scenario}")] = oc.metrics()
        for cc in self.continuation:
            out[(cc.backend, f"continuation:{cc.scenario}")] = cc.metrics()
        return out

    def orbit_grid_sizes(self) -> dict[tuple[str, str], int]:
        return {(oc.backend, f"orbit:{oc.scenario}"): int(oc.omegas.size) for oc in self.orbits}


def split_overrides(overrides: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(physics overrides for truth and test, integration overrides for the test only)."""
    phys, test = {}, {}
    for k, v in overrides.items():
        if k.startswith(TEST_ONLY_PREFIXES) or k in TEST_ONLY_KEYS:
            test[k] = v
        else:
            phys[k] = v
    return phys, test


def resolve_backends(spec: str | list[str] | None) -> tuple[list[str], dict[str, str]]:
    """(loadable backends, {name: why skipped}) for "all", a comma list or a list.

    An unknown name is a user error; a registered backend that fails to load is skipped with
    its reason (engines land one by one, each is included as soon as it loads).
    """
    from pendulab.registry import backend_names, get_backend

    known = backend_names()
    if spec is None or spec == "all":
        names = list(known)
    else:
        names = [n.strip() for n in (spec.split(",") if isinstance(spec, str) else spec)
                 if n.strip()]
        for n in names:
            if n not in known:
                raise ScenarioError(f"--backends: '{n}' is not a registered backend "
                                    f"(registered: {', '.join(known)})")
    ok, skipped = [], {}
    for n in names:
        try:
            get_backend(n)
            ok.append(n)
        except Exception as exc:  # a backend still being written must not stop the others
            skipped[n] = f"cannot load: {type(exc).__name__}: {exc}"
    return ok, skipped


def _run_one(sc_test, backend: str, ref, sc_truth, horizon: Horizon, name: str) -> BackendRun:
    import pendulab
    from pendulab.backend import UnsupportedScenario
    from pendulab.validation.metrics import compare

    try:
        traj = pendulab.simulate(sc_test, backend=backend)
    except UnsupportedScenario as exc:
        return BackendRun(backend, name, None, {}, f"unsupported: {exc}")
    except ScenarioError:
        raise  # a bad --set value is the user's to fix (exit 2)
    except Exception as exc:  # an engine crash is a result: every gated metric fails
        return BackendRun(backend, name, None, {"status_match": 0.0, "coverage": 0.0},
                          f"failed: {type(exc).__name__}: {exc}")
    m = compare(traj, ref, sc_truth, horizon=horizon.t_end)
    note = "" if traj.attrs.get("status") == ref.attrs.get("status") else (
        f"status {traj.attrs.get('status')} (reference: {ref.attrs.get('status')})")
    return BackendRun(backend, name, traj, m, note)


def _scenario_entry(name: str, backends: list[str], phys, test) -> ScenarioResult:
    import pendulab
    from pendulab.validation.horizon import comparison_horizon

    truth = pendulab.load_scenario(name, phys)
    ref = pendulab.simulate(truth, backend="reference")
    horizon = comparison_horizon(truth, ref)
    sr = ScenarioResult(name, truth, horizon, ref)
    for b in backends:
        ov = validation_overrides(b, test)
        sc = truth.replace(**ov) if ov else truth
        sr.runs[b] = _run_one(sc, b, ref, truth, horizon, name)
    return sr


def _convergence_entry(name: str, backends: list[str], phys, test,
                       full: bool) -> list[ConvergenceStudy]:
    import pendulab
    from pendulab.validation.convergence import convergence_study
    from pendulab.validation.horizon import comparison_horizon

    truth = pendulab.load_scenario(name, phys)
    ref = pendulab.simulate(truth, backend="reference")
    horizon = comparison_horizon(truth, ref)
    out = []
    for b in backends:
        ov = validation_overrides(b, test)
        try:
            st = convergence_study(truth, b, ref, overrides=ov, full=full,
                                   horizon=horizon.t_end)
        except ScenarioError as exc:
            from pendulab.backend import UnsupportedScenario

            if not isinstance(exc, UnsupportedScenario):
                raise
            st = ConvergenceStudy(b, truth.full_name, "", note=f"unsupported: {exc}")
        out.append(st)
    return out


def _orbit_entry(name: str, backends: list[str], phys, test, settings: OrbitSettings,
                 execution: OrbitExecution) -> list[OrbitComparison]:
    """Every backend's orbit diagram against the reference's (:mod:`.bifurcation`); the
    reference row without test overrides is the reference itself (exactly zero)."""
    import pendulab
    from pendulab.validation.bifurcation import compare_orbit_diagrams, run_comparison

    truth = pendulab.load_scenario(name, phys)
    engines, itself = [], False
    for b in backends:
        ov = validation_overrides(b, test)
        if b == "reference" and not ov:
            itself = True  # identical runs: the comparison is exactly zero
        else:
            engines.append((b, truth.replace(**ov) if ov else truth))
    ref, diagrams, _ = run_comparison(truth, engines, settings, executor=execution.executor,
                                      workers=execution.workers,
                                      store_root=execution.store_root,
                                      resume=execution.resume)
    out = [compare_orbit_diagrams(ref, ref, truth.full_name, settings)] if itself else []
    out += [compare_orbit_diagrams(ref, d, truth.full_name, settings) for d in diagrams]
    return out


def _capabilities(backends: list[str]) -> dict[str, tuple[frozenset, str]]:
    import inspect

    from pendulab.registry import get_backend

    out = {}
    for b in backends:
        be = get_backend(b)
        # the engine's own account: its class docstring, or its package's when that says more
        cls = type(be)
        doc = inspect.getdoc(cls) or ""
        package = sys.modules.get(cls.__module__.rpartition(".")[0]) or inspect.getmodule(cls)
        pkg_doc = inspect.getdoc(package) or ""
        out[b] = (frozenset(be.capabilities), doc if len(doc) >= len(pkg_doc) else pkg_doc)
    return out


def run_validation(scenarios=None, backends="all", overrides: dict[str, Any] | None = None,
                   full: bool = False, *, orbit_settings: OrbitSettings | None = None,
                   orbit_execution: OrbitExecution | None = None,
                   verbose: bool = True) -> ValidationResults:
    """Run the validation (see the module docstring) and return its results.

    ``scenarios``: entry names (default :data:`QUICK_SET`, or :data:`FULL_SET` with ``full``);
    ``backends``: "all", a comma list or a list of names; ``overrides``: dotted keys;
    ``orbit_execution``: how the orbit diagrams run (default: local processes, temporary
    stores).
    """
    t0 = time.perf_counter()
    names, skipped = resolve_backends(backends)
    entries = list(scenarios) if scenarios else list(FULL_SET if full else QUICK_SET)
    phys, test = split_overrides(dict(overrides or {}))
    res = ValidationResults(names, skipped, dict(overrides or {}), full)
    settings = orbit_settings or (STANDARD if full else CI)
    for entry in entries:
        t_entry = time.perf_counter()
        if entry.startswith("convergence:"):
            res.convergence += _convergence_entry(entry.split(":", 1)[1], names, phys, test,
                                                  full)
        elif entry.startswith("continuation:"):
            from pendulab.validation.continuation_agreement import continuation_entry

            res.continuation += continuation_entry(entry.split(":", 1)[1], names, phys, test)
        elif entry.startswith("orbit:"):
            res.orbits += _orbit_entry(entry.split(":", 1)[1], names, phys, test, settings,
                                       orbit_execution or OrbitExecution())
        else:
            res.scenarios.append(_scenario_entry(entry, names, phys, test))
        res.entry_times[entry] = time.perf_counter() - t_entry
        if verbose:
            print(f"validate: {entry} done in {res.entry_times[entry]:.1f} s", file=sys.stderr)
    res.capabilities = _capabilities(names)
    res.wall_time = time.perf_counter() - t0
    return res


def fmt(v: float) -> str:
    """A compact number for tables (``-`` for NaN)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.3g}"
