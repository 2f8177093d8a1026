"""Where the fields a native control callback reads sit inside MuJoCo's ``mjData`` struct.

A callback compiled to machine code (:mod:`.native_control`) receives the raw ``mjData*`` and
must find ``time`` and the array pointers ``qpos``, ``qvel``, ``qacc``, ``qfrc_applied`` and
``userdata`` by byte offset, and, in the ``mjModel*``, the size ``nuserdata`` (so that it leaves
alone any model that does not carry pendulab's block). The Python bindings expose the structs'
addresses (``_address``) and the arrays (numpy views whose ``ctypes.data`` is the pointer
stored in the struct), but not the offsets, and they change between MuJoCo versions. So they
are found once per process on tiny models: each pointer field is the word holding that array's
address, ``time`` the word holding a value set for the probe (checked with a second value),
``nuserdata`` the int equal to two probe models' distinct sizes, and :meth:`DataLayout.check`
confirms them on every model and ``mjData`` a native callback will run on.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import mujoco

__all__ = ["DataLayout", "data_layout"]

#: the arrays the callback reads or writes, as ``mjData`` attribute names
POINTER_FIELDS = ("qpos", "qvel", "qacc", "qfrc_applied", "userdata")
_WORD = 8
#: the struct holds ~160 kB of statistics before the state (MuJoCo 3.x / 4.x); the scan stops
#: as soon as every field is found, so it never reads past the fields it looks for
_SCAN_LIMIT = 1 << 22
_PROBE_TIMES = (1.2345678901234567e-123, -7.654321098765432e-211)
_PROBE_XML = """<mujoco><size nuserdata="{n}"/><worldbody><body>
<joint type="slide"/><geom size="0.1" mass="1"/></body></worldbody></mujoco>"""
_PROBE_SIZES = (12345, 23457)
#: mjModel's sizes come first in the struct
_MODEL_SCAN_LIMIT = 1 << 14


@dataclass(frozen=True)
class DataLayout:
    """Byte offsets (from the ``mjData`` address) of ``time`` (a double) and of the pointer
    fields :data:`POINTER_FIELDS`; ``nuserdata``: from the ``mjModel`` address (an int)."""

    time: int
    qpos: int
    qvel: int
    qacc: int
    qfrc_applied: int
    userdata: int
    nuserdata: int

    def as_tuple(self) -> tuple[int, int, int, int, int, int, int]:
        return (self.time, self.qpos, self.qvel, self.qacc, self.qfrc_applied, self.userdata,
                self.nuserdata)

    def check(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Raise RuntimeError unless the offsets address ``model``'s and ``data``'s own
        fields."""
        base = data._address
        wrong = [name for name in POINTER_FIELDS
                 if ctypes.c_uint64.from_address(base + getattr(self, name)).value
                 != getattr(data, name).ctypes.data]
        if ctypes.c_double.from_address(base + self.time).value != data.time:
            wrong.append("time")
        if ctypes.c_int.from_address(model._address + self.nuserdata).value != model.nuserdata:
            wrong.append("nuserdata")
        if wrong:
            raise RuntimeError(f"mjData layout of mujoco {mujoco.__version__}: the probed "
                               f"offsets of {', '.join(wrong)} do not hold them")


@functools.cache
def data_layout() -> DataLayout:
    """The offsets of this process's MuJoCo build (probed once, see the module docstring)."""
    models = [mujoco.MjModel.from_xml_string(_PROBE_XML.format(n=n)) for n in _PROBE_SIZES]
    model = models[0]
    data = mujoco.MjData(model)
    base = data._address
    pointers = {getattr(data, name).ctypes.data: name for name in POINTER_FIELDS}
    data.time = _PROBE_TIMES[0]
    found: dict[str, int] = {}
    offset = 0
    while len(found) < len(POINTER_FIELDS) + 1 and offset < _SCAN_LIMIT:
        name = pointers.get(ctypes.c_uint64.from_address(base + offset).value)
        if name is not None and name not in found:
            found[name] = offset
        if "time" not in found and \
                ctypes.c_double.from_address(base + offset).value == data.time:
            data.time = _PROBE_TIMES[1]  # the same word must follow a second value
            if ctypes.c_double.from_address(base + offset).value == data.time:
                found["time"] = offset
            data.time = _PROBE_TIMES[0]
        offset += _WORD
    for offset in range(0, _MODEL_SCAN_LIMIT, 4):
        if all(ctypes.c_int.from_address(m._address + offset).value == m.nuserdata
               for m in models):
            found["nuserdata"] = offset
            break
    missing = [n for n in ("time", *POINTER_FIELDS, "nuserdata") if n not in found]
    if missing:
        raise RuntimeError(f"mjData layout of mujoco {mujoco.__version__}: "
                           f"{', '.join(missing)} not found")
    layout = DataLayout(**found)
    data.time = 0.0
    layout.check(model, data)
    return layout
