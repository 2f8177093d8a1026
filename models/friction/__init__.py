"""Pulley-bearing friction laws of the reference model, engine-free.

The generated equations take the signed friction coefficients f1, f2 of the two pulleys as
inputs (kappa_i = f_i sqrt(2 (1 - cos alpha_i))), so a friction law only has to produce them:

- :class:`~.coulomb_viscous.CoulombViscous` (``friction.model = "coulomb_viscous"``):
  f_i = mu_i tanh(v_i / eps) plus the viscous d_i v_i, a smooth right-hand side;
- :class:`~.stick_slip.StickSlip` (``"stick_slip"``): exact Karnopp-type switching between
  stick and slip with events (:func:`~.stick_slip.integrate_stick_slip`);
- :class:`~.lugre.LuGre` (``"lugre"``): one bristle state per pulley.

All three are compiled in :mod:`pendulab.models.kernel`; these classes are thin wrappers for
engines, tests and documentation.
"""

from pendulab.models.friction.coulomb_viscous import CoulombViscous
from pendulab.models.friction.lugre import LuGre
from pendulab.models.friction.stick_slip import StickSlip, integrate_stick_slip

__all__ = ["CoulombViscous", "LuGre", "StickSlip", "integrate_stick_slip"]
