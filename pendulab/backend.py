"""The Backend contract: options, capabilities and refusals, and the engine template.

A backend is a subclass of :class:`Backend`: ``name``, ``capabilities`` (what it can run, in the
vocabulary of :func:`required_capabilities`), the option schema ``OPTIONS`` of its scenario
table ``[backends.<name>]``, the ``ACCURATE_OPTIONS`` that meet the agreement targets, the
refinement knob ``TIMESTEP_OPTION`` / ``TIMESTEPS`` of its convergence study, and
``simulate(scenario, *, t_eval=None, initial_state=None) -> xarray.Dataset``. It says what it
cannot do before it starts, by raising :class:`UnsupportedScenario` (a user error, exit code 2)
for every capability the scenario requires that it lacks.

A multibody engine subclasses :class:`EngineBackend` and writes only its run
(:meth:`EngineBackend._run`: world positions and velocities, cable tension, friction and
solenoid forces, slack flags, status at the output times it reached); the template does the
bookkeeping once: options, refusals, output times, initial state, wall time, progress, the l1
bounds, the generalized coordinates, the energy and the Trajectory.
"""

from __future__ import annotations

import dataclasses
import time as _time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from pendulab.models import geometry
from pendulab.models.geometry import WorldState
from pendulab.options import Option, non_negative, positive, resolve_options
from pendulab.progress import bar
from pendulab.scenario import Scenario, ScenarioError

if TYPE_CHECKING:  # xarray (with pandas) costs seconds to import: only where a run writes one
    import xarray as xr

__all__ = ["CAPABILITIES", "ENGINE_CAPABILITIES", "Backend", "EngineBackend", "EngineRun",
           "Option", "Progress", "Requirement", "UnsupportedScenario", "initial_vector",
           "l1_bound", "non_negative", "output_times", "positive", "refusals",
           "required_capabilities", "requirements", "resolve_options"]


class UnsupportedScenario(ScenarioError):
    """The backend cannot represent something the scenario asks for."""


# ---------------------------------------------------------------------------------------------
# capabilities


@dataclass(frozen=True)
class Requirement:
    """A capability a scenario requires and the scenario key (and value) that requires it."""

    capability: str
    key: str
    value: Any
    note: str = ""


def requirements(scenario: Scenario) -> list[Requirement]:
    """Every capability ``scenario`` requires, with the key that requires it."""
    r, e, c, f = scenario.rig, scenario.excitation, scenario.coils, scenario.friction
    out = [Requirement(f"{r.cable}_cable", "rig.cable", r.cable),
           Requirement(f"connection_{r.connection}", "rig.connection", r.connection)]
    if r.connection == "cable":
        out.append(Requirement(f"{r.link}_link", "rig.link", r.link))
    if e.kind == "sine":
        out.append(Requirement("sine", "excitation.kind", e.kind))
    elif e.kind == "crank":
        out.append(Requirement(f"crank_{e.crank.mode}", "excitation.crank.mode", e.crank.mode))
    if c.enabled:
        out.append(Requirement("solenoid", "coils.enabled", c.enabled))
        if c.switching != "none":
            out.append(Requirement("switching", "coils.switching", c.switching))
    if f.model != "none":
        out.append(Requirement(f.model, "friction.model", f.model))
        out.append(Requirement(f"{f.normal_tension}_normal_tension", "friction.normal_tension",
                               f.normal_tension))
        if f.model == "stick_slip" and r.connection == "cable" and r.link == "unilateral":
            # nor an m1-m2 rope that goes slack
            out.append(Requirement("unilateral_stick_slip", "friction.model", f.model,
                                   "with rig.link = 'unilateral'"))
        elif f.model == "stick_slip" and r.cable == "unilateral":
            # the stick-slip switching integrator carries a taut cable only
            out.append(Requirement("unilateral_stick_slip", "friction.model", f.model,
                                   "with rig.cable = 'unilateral'"))
    return out


def required_capabilities(scenario: Scenario) -> frozenset[str]:
    """The capabilities a backend needs to run ``scenario``."""
    return frozenset(q.capability for q in requirements(scenario))


#: every capability :func:`required_capabilities` can ask for
CAPABILITIES = frozenset({
    "bilateral_cable", "unilateral_cable", "unilateral_link", "bilateral_link",
    "connection_spring", "connection_cable", "connection_none",
    "sine", "crank_slider_sine", "crank_servo_sine", "solenoid", "switching",
    "coulomb_viscous", "stick_slip", "lugre", "unilateral_stick_slip",
    "quasi_static_normal_tension", "dynamic_normal_tension",
})

#: what the three multibody engines share (each adds pendulab's force elements on top)
# (their m1-m2 rope of connection "cable" is tension-only: none has the reference's rigid rod)
ENGINE_CAPABILITIES = CAPABILITIES - {"stick_slip", "lugre", "unilateral_stick_slip",
                                      "bilateral_link"}


def refusals(scenario: Scenario, backend: str,
             capabilities: frozenset[str]) -> list[UnsupportedScenario]:
    """One :class:`UnsupportedScenario` per required capability the backend lacks."""
    missing = required_capabilities(scenario) - capabilities
    return [UnsupportedScenario(
        f"scenario key '{q.key}' = {q.value!r}{' ' + q.note if q.note else ''}: not supported "
        f"by the {backend} backend (it lacks the capability '{q.capability}')")
        for q in requirements(scenario) if q.capability in missing]


# ---------------------------------------------------------------------------------------------
# output times and the initial state


def output_times(scenario: Scenario, t_eval=None) -> np.ndarray:
    """The sample times (s), a fresh writable array: ``t_eval`` or t_start ... t_end every
    ``dt_output``."""
    sim = scenario.simulation
    if t_eval is not None:
        # a copy: a read-only t_eval (``traj.time.values``) must not reach compiled code
        t = np.array(t_eval, dtype=float)
        if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) <= 0):
            raise ScenarioError("t_eval: expected a non-empty, strictly increasing 1-D array")
        return t
    n = int(round((sim.t_end - sim.t_start) / sim.dt_output))
    return sim.t_start + sim.dt_output * np.arange(n + 1)


def initial_vector(scenario: Scenario, initial_state=None) -> np.ndarray:
    """The 8-vector [l1, l2, phi1, phi2, rates] (m, rad, m/s, rad/s) the run starts from."""
    y0 = np.array(scenario.initial_state() if initial_state is None else initial_state,
                  dtype=float)
    if y0.shape != (8,):
        raise ScenarioError(f"initial_state: expected 8 values, got shape {y0.shape}")
    if not np.all(np.isfinite(y0)):
        raise ScenarioError(f"initial_state = {y0.tolist()}: not finite")
    if scenario.rig.connection in ("cable", "none"):
        y0[[1, 5]] = 0.0
    if scenario.rig.connection == "none":
        y0[[3, 7]] = 0.0
    return y0


# ---------------------------------------------------------------------------------------------
# the contract


class Backend(ABC):
    """A backend: name, capabilities, options and ``simulate``.

    ``TIMESTEP_OPTION`` names the option a timestep-refinement study varies (None: none);
    ``TIMESTEPS`` are its values (s), coarse to fine, empty for ``base * 2**k`` around the
    accurate value.
    """

    name: ClassVar[str]
    capabilities: ClassVar[frozenset[str]]
    OPTIONS: ClassVar[Mapping[str, Option]] = {}
    ACCURATE_OPTIONS: ClassVar[Mapping[str, Any]] = {}
    TIMESTEP_OPTION: ClassVar[str | None] = None
    TIMESTEPS: ClassVar[tuple[float, ...]] = ()

    def check(self, scenario: Scenario) -> dict[str, Any]:
        """The resolved ``[backends.<name>]`` options; raises, before any work, for a bad
        option and for the first required capability the backend lacks."""
        opts = resolve_options(scenario, self.name, self.OPTIONS)
        step = opts.get(self.TIMESTEP_OPTION) if self.TIMESTEP_OPTION else None
        sim = scenario.simulation
        if isinstance(step, float) and sim.span() / step > sim.max_steps:
            # a fixed step must not need more steps than the run may take
            raise ScenarioError(
                f"scenario key 'backends.{self.name}.{self.TIMESTEP_OPTION}' = {step!r}: must "
                f"be >= (t_end - t_start) / simulation.max_steps = "
                f"{sim.span() / sim.max_steps:.6g} s")
        refused = refusals(scenario, self.name, self.capabilities)
        if refused:
            raise refused[0]
        return opts

    @abstractmethod
    def simulate(self, scenario: Scenario, *, t_eval=None, initial_state=None) -> xr.Dataset:
        """Run ``scenario``; the Trajectory at ``t_eval`` (default: the scenario's grid)."""


@dataclass
class EngineRun:
    """What an engine's run produced at the output times it reached (model frame, SI).

    ``tension`` is the cable tension at M (N), ``friction`` the pulley friction tension jump
    T_R (N), ``F_em`` the solenoid force on M (N, upward), ``slack`` True where the engine's
    cable carried no tension. ``status`` says why the run stopped after its last sample
    (:data:`pendulab.trajectory.STATUSES`); ``extra`` are additional variables
    ``{name: (values, unit)}`` and ``attrs`` additional Trajectory attributes.
    """

    time: np.ndarray
    world: WorldState
    tension: np.ndarray
    friction: np.ndarray
    F_em: np.ndarray
    slack: np.ndarray
    status: str
    extra: dict[str, tuple[np.ndarray, str]] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)

    def head(self, n: int) -> EngineRun:
        """The first ``n`` samples."""
        return dataclasses.replace(
            self, time=self.time[:n], world=self.world.head(n), tension=self.tension[:n],
            friction=self.friction[:n], F_em=self.F_em[:n], slack=self.slack[:n],
            extra={k: (v[:n], u) for k, (v, u) in self.extra.items()})


def l1_bound(l1: float, yM: float, X0: float, slack: bool, rig) -> str | None:
    """The reference model's bound status of one sample, or None inside the bounds:
    m1 against the moving pulley (l1 <= rig.l1_min, the pulley's radius plus m1's: the
    reference kernel's event EV_L1_LOWER), M at its pulley (yM <= 0) or, taut,
    l1 >= Ln - s - X0."""
    if l1 <= rig.l1_min:
        return "l1_lower_bound"
    if yM <= 0.0 or (not slack and l1 >= rig.Ln - rig.s - X0):
        return "l1_upper_bound"
    return None


def _first_bound(l1: np.ndarray, run: EngineRun, rig) -> tuple[int, str | None]:
    w = run.world
    for k in range(l1.size):
        why = l1_bound(float(l1[k]), float(w.yM[k]), float(w.X0[k]), bool(run.slack[k]), rig)
        if why:
            return k, why
    return l1.size, None


#: ``progress(t)``: the engine reached simulated time t (s); it returns True when the run must
#: stop (its wall-clock budget ``simulation.max_wall_time`` is spent): the engine then ends
#: with status ``"budget_exceeded"`` after the samples it has
Progress = Callable[[float], bool]
BUDGET_EXCEEDED = "budget_exceeded"


class EngineBackend(Backend):
    """A multibody engine: subclasses write :meth:`_run` (and may extend
    :meth:`rope_stiffness`); :meth:`simulate` is the shared template."""

    TIMESTEP_OPTION = "timestep"

    @abstractmethod
    def engine_version(self) -> str:
        """The engine and its version, for provenance."""

    @abstractmethod
    def _run(self, scenario: Scenario, opts: dict[str, Any], times: np.ndarray,
             y0: np.ndarray, progress: Progress) -> EngineRun:
        """Run from ``y0`` at ``times[0]`` over ``times`` (s); call ``progress(t)`` with the
        simulated time reached after every output interval and stop, with status
        ``"budget_exceeded"``, when it returns True."""

    def rope_stiffness(self, scenario: Scenario) -> float:
        """Stiffness (N/m) of the engine's tension-only m1-m2 rope (connection "cable") whose
        elastic energy counts in ``energy``; 0 for a rope that is a hard constraint."""
        return 0.0

    def simulate(self, scenario: Scenario, *, t_eval=None, initial_state=None) -> xr.Dataset:
        opts = self.check(scenario)
        times = output_times(scenario, t_eval)
        y0 = initial_vector(scenario, initial_state)
        t0, t1 = float(times[0]), float(times[-1])
        start = _time.perf_counter()
        deadline = start + scenario.simulation.max_wall_time
        with bar(t1 - t0, self.name, "s") as pb:
            reached = [t0]

            def progress(t: float) -> bool:
                pb.update(float(t) - reached[0])
                reached[0] = float(t)
                return _time.perf_counter() > deadline

            if times.size == 1:
                # one sample, the initial state: an engine needs an interval to build its
                # world, so it runs one output step, of which the first sample is kept
                step = np.array([t0, t0 + scenario.simulation.dt_output])
                run = self._run(scenario, opts, step, y0, lambda t: False).head(1)
                run.status = "completed" if run.time.size else run.status
            else:
                run = self._run(scenario, opts, times, y0, progress)
        wall = _time.perf_counter() - start
        if run.status == "completed" and run.time.size < times.size:
            # an engine that stopped early without saying why ran out of its budget
            run.status = BUDGET_EXCEEDED if wall > scenario.simulation.max_wall_time \
                else run.status
        return self._trajectory(scenario, run, wall)

    def _trajectory(self, scenario: Scenario, run: EngineRun, wall: float) -> xr.Dataset:
        r = scenario.rig
        state = geometry.generalized_state(run.world, r.l20)
        k, why = _first_bound(state[:, 0], run, r)
        status = run.status
        if why is not None:
            # the bound came first: what the engine did after it is not the model's
            run, state, status = run.head(k), state[:k], why
        w = run.world
        l2 = state[:, 1]
        if r.connection == "spring":
            elastic = 0.5 * r.k * l2**2
        elif r.connection == "cable":
            elastic = 0.5 * self.rope_stiffness(scenario) * np.maximum(l2, 0.0) ** 2
        else:
            elastic = np.zeros_like(l2)
        energy = geometry.mechanical_energy(w, r) + elastic
        cable_length = geometry.cable_length(w.yM, w.X0, state[:, 0], r.s)
        n = run.time.size
        from pendulab.trajectory import make_trajectory

        return make_trajectory(
            scenario, run.time, state, X0=w.X0, tension=run.tension, friction=run.friction,
            F_em=run.F_em, energy=energy, status=status, backend=self.name,
            engine_version=self.engine_version(), wall_time=wall,
            positions=w.positions(r.l20), slack=np.asarray(run.slack, dtype=bool),
            extra={"cable_stretch": (cable_length - r.Ln, "m"), "yM_dot": (w.yM_dot, "m/s"),
                   **run.extra},
            attrs={"min_tension": float(np.min(run.tension)) if n else float("nan"),
                   **run.attrs})
