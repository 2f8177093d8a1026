"""What the exponents a run reports mean, one text per kind of tangent, stored with every
result that holds exponents. Apart from the modules that compute them, so that writing a
result's attributes does not import the compiled kernel (about 0.7 s of a ``pendulab sweep``
without exponents)."""

from __future__ import annotations

__all__ = ["ENGINE_EXPONENT_CONVENTION", "EXPONENT_CONVENTION"]

EXPONENT_CONVENTION = (  # the reference: exact tangents
    "exponents of the 8-D state [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] of the forced "
    "system without a phase variable (no structural zero exponent), 1/s, sorted descending; "
    "QR (Benettin/Shimada-Nagashima) on the variational equations"
)

ENGINE_EXPONENT_CONVENTION = (  # an engine: finite differences
    "exponents of the 8-D state [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] of the forced "
    "system without a phase variable (no structural zero exponent), 1/s, sorted descending; "
    "QR (Benettin/Shimada-Nagashima) on the stroboscopic map, re-orthonormalised every forcing "
    "period, forward-difference tangents"
)
