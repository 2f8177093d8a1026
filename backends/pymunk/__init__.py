"""The pymunk backend (Chipmunk 2-D, fixed-step semi-implicit Euler); entry point 'pymunk'.

Capability matrix paragraph (README): pymunk represents natively the three point masses with
gravity, M's vertical guide (``GrooveJoint``), the slider as a kinematic body, the m1-m2 link
as a ``DampedSpring`` or a tension-only ``SlideJoint`` rope, and the time integration
(first order). pendulab adds the cable over the two pulleys as a tension-only penalty force
element (pymunk has no pulley joint and no user constraints) applied in a pre-solve callback
at every step, the pulley-bearing friction and the solenoid force on that element from the
shared compiled actuator kernels, the crank drive as the slider's prescribed motion, and
optional Richardson extrapolation (``richardson = true``) for second-order accuracy.
Stick-slip and LuGre friction are not supported.
"""

from .backend import PymunkBackend

OPTIONS = PymunkBackend.OPTIONS
ACCURATE_OPTIONS = PymunkBackend.ACCURATE_OPTIONS

__all__ = ["ACCURATE_OPTIONS", "OPTIONS", "PymunkBackend"]
