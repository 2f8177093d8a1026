"""pendulab: a double variable-length pendulum with counterweight, kinematic excitation and
electromagnetic forcing, described once as physics and run on four backends.

    import pendulab
    sc = pendulab.load_scenario("fig09_bifurcation", overrides={"excitation.omega": 8.168})
    traj = pendulab.simulate(sc, backend="reference")   # an xarray.Dataset
"""

from __future__ import annotations

from pendulab import models
from pendulab.errors import UserError
from pendulab.scenario import Scenario, ScenarioError, list_scenarios, load_scenario

__version__ = "0.1.0"

__all__ = ["Scenario", "ScenarioError", "UserError", "load_scenario", "list_scenarios",
           "simulate", "models", "__version__"]


def simulate(scenario: Scenario | str, backend: str = "reference", *, t_eval=None,
             initial_state=None, overrides=None):
    """Run a scenario on a backend; returns the Trajectory (``xarray.Dataset``)."""
    from pendulab.registry import get_backend

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, overrides)
    elif overrides:
        scenario = scenario.replace(**overrides)
    return get_backend(backend).simulate(scenario, t_eval=t_eval, initial_state=initial_state)
