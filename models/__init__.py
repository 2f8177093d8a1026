"""What the rig IS, engine-free: parameters, geometry, generated equations, energy, actuators.

``rhs(scenario, t, y)`` and ``energy(scenario, t, y)`` are plain Python callables on the
8-vector y = [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (taut cable) backed by the compiled
kernels of :mod:`pendulab.models.kernel`. For the exact stick-slip law the mode (slip direction
of each bearing, or stick) is the one the state implies, as the integrator would start in it.
"""

from __future__ import annotations

import numpy as np

from . import parameters as P

_PACK_CACHE: dict = {}


def _packed(scenario):
    key = scenario.hash
    if key not in _PACK_CACHE:
        from .parameters import pack

        _PACK_CACHE.clear()
        _PACK_CACHE[key] = pack(scenario)
    return _PACK_CACHE[key]


def _full(packed, y):
    y = np.asarray(y, dtype=float)
    out = np.zeros(packed.n_state)
    out[: y.size] = y
    return out


def _mode(packed, t: float, y: np.ndarray) -> int:
    """The taut mode the state implies: 0 for the smooth laws; for stick-slip the slip
    direction from each sliding speed, or stick where a bearing is at rest and its static
    capacity holds (y is a copy: the law zeroes a stuck speed exactly)."""
    from .friction.stick_slip import ss_initial_mode

    if packed.p[P.FRICTION] != P.FRICTION_STICK_SLIP:
        return 0
    return int(ss_initial_mode(t, y.copy(), packed.p))


def rhs(scenario, t: float, y) -> np.ndarray:
    """dy/dt of the reference model (taut cable) at time t (s), state y (SI)."""
    from . import kernel

    pk = _packed(scenario)
    yy = _full(pk, y)
    d = np.empty_like(yy)
    kernel.rhs(float(t), yy, pk.p, _mode(pk, float(t), yy), d)
    return d[: np.asarray(y).size]


def energy(scenario, t: float, y) -> float:
    """Mechanical energy T + U (J) at time t (s), state y."""
    from . import kernel

    pk = _packed(scenario)
    return float(kernel.energy(float(t), _full(pk, y), pk.p, 0))


def jacobian(scenario, t: float, y) -> np.ndarray:
    """d(rhs)/dy (8x8) from the generated derivatives (taut cable, smooth friction)."""
    from . import kernel

    pk = _packed(scenario)
    J = np.zeros((8, 8))
    kernel.jacobian(float(t), _full(pk, y), pk.p, J)
    return J


def tensions(scenario, t: float, y) -> dict[str, float]:
    """Cable tension at M (T0), friction jump T_R = T2 - T0 and the solenoid force (N)."""
    from . import kernel

    pk = _packed(scenario)
    yy = _full(pk, y)
    qdd, T0, T_R, Fem, f1, f2 = kernel.accelerations(float(t), yy, pk.p, _mode(pk, float(t), yy))
    return {"T0": T0, "T2": T0 + T_R, "T_R": T_R, "F_em": Fem, "qdd": qdd}
