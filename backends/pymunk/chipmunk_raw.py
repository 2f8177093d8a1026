"""Chipmunk's body and space structs, which pymunk's cffi module declares opaque, by offset.

Compiled code (numba) cannot call Chipmunk's accessors that take or return a ``cpVect`` by
value, nor see the structs, so the cable kernel reads a body's position and velocity and
writes its force at their byte offsets in ``struct cpBody`` (Chipmunk 7: ``p`` at 64, ``v`` at
80, ``f`` at 96), finds its data through ``cpSpace.userData`` (offset 72; pymunk itself never
sets a space's user data) and calls ``cpSpaceStep`` through its address. :func:`verify_layout`
checks every offset against the accessors on the bodies of each scene it is given, so a
Chipmunk with another layout fails loudly at build time instead of reading wrong memory.
"""

from __future__ import annotations

import pymunk
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from pymunk._chipmunk_cffi import ffi, lib

#: float64 index of the position, velocity and force vectors (x, y) in ``struct cpBody``
BODY_POSITION = 8
BODY_VELOCITY = 10
BODY_FORCE = 12
#: float64 words of ``struct cpBody`` the kernel reads (up to the force's y)
BODY_WORDS = BODY_FORCE + 2
#: pointer-sized index of ``userData`` in ``struct cpSpace``
SPACE_USER_DATA = 9


class ChipmunkLayoutError(RuntimeError):
    """pymunk's Chipmunk does not lay its structs out the way the compiled cable reads them."""


def address(cdata: object) -> int:
    """The address (int) a cffi pointer holds."""
    return int(ffi.cast("uintptr_t", cdata))


def space_step_address() -> int:
    """Address of Chipmunk's ``void cpSpaceStep(cpSpace *space, cpFloat dt)``."""
    return address(ffi.addressof(lib, "cpSpaceStep"))


def verify_layout(space: object, bodies: list[object]) -> None:
    """Check the offsets above against Chipmunk's accessors on ``space`` and its ``bodies``
    (pymunk objects); the bodies' forces are left zero, the space's user data NULL.

    Raises :class:`ChipmunkLayoutError` naming the field that does not match.
    """
    def fail(what: str) -> None:
        raise ChipmunkLayoutError(
            f"pymunk {pymunk.version}: {what} is not where the compiled cable reads it; "
            "this backend supports the Chipmunk 7 layout of pymunk 7")

    for body in bodies:
        raw = ffi.cast("double *", body._body)
        p = lib.cpBodyGetPosition(body._body)
        v = lib.cpBodyGetVelocity(body._body)
        if (raw[BODY_POSITION], raw[BODY_POSITION + 1]) != (p.x, p.y):
            fail("cpBody.p")
        if (raw[BODY_VELOCITY], raw[BODY_VELOCITY + 1]) != (v.x, v.y):
            fail("cpBody.v")
        # a force no state can have, then back to zero (a fresh body's force)
        lib.cpBodySetForce(body._body, (1.25e-3, -2.5e5))
        ok = (raw[BODY_FORCE], raw[BODY_FORCE + 1]) == (1.25e-3, -2.5e5)
        lib.cpBodySetForce(body._body, (0.0, 0.0))
        if not ok:
            fail("cpBody.f")
    words = ffi.cast("uintptr_t *", space._space)
    marker = ffi.cast("void *", 0x5EED5EED0)
    lib.cpSpaceSetUserData(space._space, marker)
    ok = words[SPACE_USER_DATA] == address(marker)
    lib.cpSpaceSetUserData(space._space, ffi.NULL)
    if not ok:
        fail("cpSpace.userData")


# --- compiled access ---------------------------------------------------------------------------

@intrinsic
def space_step(typingctx, fn_addr, space_addr, dt):
    """Call ``cpSpaceStep`` at address ``fn_addr`` on the space at ``space_addr`` with step
    ``dt`` (s) (compiled code only; the address is an argument, so the compiled loop caches)."""
    if not (isinstance(fn_addr, types.Integer) and isinstance(space_addr, types.Integer)
            and isinstance(dt, types.Float)):
        return None
    sig = types.void(fn_addr, space_addr, dt)

    def codegen(context, builder, signature, args):
        fn_type = ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer(), ir.DoubleType()])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        space = builder.inttoptr(args[1], ir.IntType(8).as_pointer())
        step = context.cast(builder, args[2], signature.args[2], types.float64)
        builder.call(fn, [space, step])
        return context.get_dummy_value()

    return sig, codegen
