"""Pulley-bearing friction laws of the reference model, engine-free.

The generated equations take the signed friction coefficients f1, f2 of the two pulleys as
inputs (kappa_i = f_i sqrt(2 (1 - cos alpha_i))), so a friction law only has to produce them:

- :mod:`.coulomb_viscous` (``friction.model = "coulomb_viscous"``): f_i = mu_i tanh(v_i / eps)
  plus the viscous d_i v_i, a smooth right-hand side;
- :mod:`.stick_slip` (``"stick_slip"``): exact Karnopp-type switching between stick and slip
  with events; the law's own modes, switch functions and switches;
- :mod:`.lugre` (``"lugre"``): one bristle state per pulley.

Each module holds its law as compiled functions and a thin class wrapping them for engines,
tests and documentation. The kernel (:mod:`pendulab.models.kernel`) imports the compiled laws
and branches on the law's code (``parameters.FRICTION_*``); nothing here imports the kernel.
"""

from pendulab.models.friction.coulomb_viscous import CoulombViscous
from pendulab.models.friction.lugre import LuGre
from pendulab.models.friction.stick_slip import StickSlip

__all__ = ["CoulombViscous", "LuGre", "StickSlip"]
