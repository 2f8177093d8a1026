"""Repository hygiene that a change could silently undo."""

from __future__ import annotations

import subprocess
import sys

PROVOKE = """
import warnings
import mujoco
from pendulab.backends.mujoco.log import MujocoWarning

model = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><body><joint type="slide"/><geom size="0.1"/></body></worldbody>'
    '</mujoco>')
data = mujoco.MjData(model)
data.qvel[0] = 1e20  # MuJoCo warns: Nan, Inf or huge value in QVEL
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    mujoco.mj_step(model, data)
assert any(issubclass(w.category, MujocoWarning) and "QVEL" in str(w.message)
           for w in caught), [str(w.message) for w in caught]
"""


def test_mujoco_warnings_leave_no_log_file_in_the_working_directory(tmp_path):
    run = subprocess.run([sys.executable, "-c", PROVOKE], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
