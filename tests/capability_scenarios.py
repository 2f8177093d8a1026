"""A short scenario requiring each capability of :data:`pendulab.backend.CAPABILITIES`
(shared by the contract tests and the toy-engine test)."""

from __future__ import annotations

from pendulab.scenario import Scenario, load_scenario

#: a short scenario requiring each capability: (bundled scenario, overrides)
_COULOMB = {"friction.model": "coulomb_viscous", "friction.mu": [0.01, 0.01]}
REQUIRING = {
    "bilateral_cable": ("engine_agreement:quick", {"rig.cable": "bilateral"}),
    "unilateral_cable": ("engine_agreement:quick", {"rig.cable": "unilateral"}),
    "connection_spring": ("engine_agreement:quick", {"rig.connection": "spring"}),
    "connection_cable": ("engine_agreement:quick", {"rig.connection": "cable"}),
    "unilateral_link": ("engine_agreement:quick", {"rig.connection": "cable",
                                                   "rig.link": "unilateral"}),
    "bilateral_link": ("engine_agreement:quick", {"rig.connection": "cable",
                                                  "rig.link": "bilateral"}),
    "connection_none": ("engine_agreement:quick", {"rig.connection": "none"}),
    "sine": ("engine_agreement:quick", {"excitation.kind": "sine"}),
    "crank_slider_sine": ("engine_agreement:crank", {"excitation.crank.mode": "slider_sine"}),
    "crank_servo_sine": ("engine_agreement:crank", {"excitation.crank.mode": "servo_sine"}),
    "solenoid": ("engine_agreement:quick", {"coils.enabled": True}),
    "switching": ("engine_agreement:quick", {"coils.enabled": True,
                                             "coils.switching": "square"}),
    "coulomb_viscous": ("engine_agreement:quick", _COULOMB),
    "quasi_static_normal_tension": ("engine_agreement:quick", {
        **_COULOMB, "friction.normal_tension": "quasi_static"}),
    "dynamic_normal_tension": ("engine_agreement:quick", {
        **_COULOMB, "friction.normal_tension": "dynamic"}),
    "stick_slip": ("engine_agreement:quick", {"friction.model": "stick_slip",
                                              "friction.mu": [0.01, 0.01]}),
    "lugre": ("engine_agreement:quick", {"friction.model": "lugre",
                                         "friction.mu": [0.01, 0.01]}),
    "unilateral_stick_slip": ("engine_agreement:quick", {
        "friction.model": "stick_slip", "friction.mu": [0.01, 0.01],
        "rig.cable": "unilateral"}),
}
T_CAPABILITY = 0.05  # s


def requiring(capability: str) -> Scenario:
    """The scenario of :data:`REQUIRING` for ``capability``, cut to ``T_CAPABILITY``."""
    name, overrides = REQUIRING[capability]
    sc = load_scenario(name, overrides)
    return sc.replace(**{"simulation.t_end": sc.simulation.t_start + T_CAPABILITY})
