"""Raw memory access from compiled code: numba intrinsics that turn an integer address (or a
``void *``) into a typed pointer.

The engines' compiled force elements (MuJoCo's control callback, pymunk's cable pre-solve) run
inside the engine's C step and read and write the engine's own structs at byte offsets that
each backend finds and checks at start-up (``backends/mujoco/data_layout.py``,
``backends/pymunk/chipmunk_raw.py``). The addresses stay arguments or values read at run time,
never constants, so the compiled functions are cached once per process layout.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic

__all__ = ["address_of", "doubles_at", "ints_at", "words_at"]


def _cast(builder, context, value, from_type, to_type):
    target = context.get_value_type(to_type)
    if isinstance(from_type, types.Integer):
        return builder.inttoptr(value, target)
    return builder.bitcast(value, target)


@intrinsic
def address_of(typingctx, ptr):
    """The integer value of a ``void *`` (compiled code only)."""
    if not isinstance(ptr, types.RawPointer):
        return None
    sig = types.uintp(ptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.uintp))

    return sig, codegen


def _pointer_at(element):
    def typer(typingctx, addr):
        if not isinstance(addr, (types.Integer, types.RawPointer)):
            return None
        sig = types.CPointer(element)(addr)

        def codegen(context, builder, signature, args):
            return _cast(builder, context, args[0], signature.args[0], signature.return_type)

        return sig, codegen

    return typer


doubles_at = intrinsic(_pointer_at(types.float64))
doubles_at.__doc__ = "``(double *) addr`` for an integer address or a ``void *``."
ints_at = intrinsic(_pointer_at(types.intc))
ints_at.__doc__ = "``(int *) addr``: to read a C ``int`` field."
words_at = intrinsic(_pointer_at(types.int64))
words_at.__doc__ = "``(int64_t *) addr``: to read a pointer or size field (64-bit platforms)."
