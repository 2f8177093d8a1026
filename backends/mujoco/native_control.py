"""The control callback as machine code: :func:`.stage_forces.stage_forces` behind a numba
``cfunc`` that MuJoCo calls from C at every RK4 stage.

The Python bindings accept a ctypes function pointer as ``mjcb_control`` and install it as the
raw C callback (MuJoCo's doc/python.rst, "Callbacks": the GIL is not acquired), so a stage
costs the forces' arithmetic instead of a Python call (about 3 us per stage before, 4 stages
per step). The callback finds its inputs through the ``mjData*`` it is given: ``time`` and the
array pointers at the offsets of :func:`.data_layout.data_layout`, and the forces' indices,
geometry and parameters in ``userdata`` (layout in :mod:`.stage_forces`); a model whose
``nuserdata`` is not that block's size gets no force. It holds no address
of its own, so one compiled callback serves every run, model and ``mjData`` of the process.

The offsets are closure constants of the compiled function: numba's cache keys a closure by its
variables' values, so a MuJoCo build with another layout compiles (and caches) its own.
"""

from __future__ import annotations

import ctypes
import functools

from numba import carray, cfunc, types

from pendulab.backends.raw_memory import address_of, doubles_at, ints_at, words_at

from .data_layout import data_layout
from .stage_forces import N_GEO, N_IDX, N_OUT, U_GEO, U_IDX, U_NQ, U_NV, U_OUT, U_P, U_SIZE
from .stage_forces import stage_forces as _stage_forces

__all__ = ["control_callback"]

_F64 = 8  # bytes per double / pointer word


def _compile(offsets: tuple[int, int, int, int, int, int, int]):
    o_time, o_qpos, o_qvel, o_qacc, o_qfrc, o_user, o_nuser = offsets

    @cfunc(types.void(types.voidptr, types.voidptr), cache=True, error_model="numpy")
    def control(model, data):
        # a model without pendulab's block (compiling a spec runs a forward pass; another
        # library's model) gets no force
        n_user = ints_at(address_of(model) + o_nuser)[0]
        if n_user < U_P:
            return
        base = address_of(data)
        ud = words_at(base + o_user)[0]
        head = carray(doubles_at(ud), (U_P,))
        if int(head[U_SIZE]) != n_user:
            return
        n_p = n_user - U_P
        nq, nv = int(head[U_NQ]), int(head[U_NV])
        _stage_forces(doubles_at(base + o_time)[0],
                      carray(doubles_at(words_at(base + o_qpos)[0]), (nq,)),
                      carray(doubles_at(words_at(base + o_qvel)[0]), (nv,)),
                      carray(doubles_at(words_at(base + o_qacc)[0]), (nv,)),
                      carray(doubles_at(words_at(base + o_qfrc)[0]), (nv,)),
                      carray(doubles_at(ud + _F64 * U_IDX), (N_IDX,)),
                      carray(doubles_at(ud + _F64 * U_GEO), (N_GEO,)),
                      carray(doubles_at(ud + _F64 * U_P), (n_p,)),
                      carray(doubles_at(ud + _F64 * U_OUT), (N_OUT,)))

    return control


@functools.cache
def control_callback() -> ctypes._CFuncPtr:
    """The ctypes function pointer to install with ``mujoco.set_mjcb_control`` (compiled, or
    loaded from numba's cache, once per process)."""
    return _compile(data_layout().as_tuple()).ctypes
