"""A non-editable install carries the package data and the plugin entry points."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_pip_install_target_has_data_and_entry_points(tmp_path):
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(target), str(ROOT)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    pkg = target / "pendulab"
    for rel in ("scenarios/fig09_bifurcation.toml", "scenarios/table1/case01.toml",
                "backends/mujoco/rig.xml", "models/generated/equations.py", "integrator/dopri.py",
                "validation/baselines.toml"):
        assert (pkg / rel).is_file(), rel
    assert not (target / "models").exists()  # no generic top-level module names installed
    eps = next(target.glob("pendulab-*.dist-info")) / "entry_points.txt"
    text = eps.read_text()
    for name in ("reference", "mujoco", "exudyn", "pymunk"):
        assert name in text
    assert "pendulab.actuators" not in text  # no plugin group the code never loads
    code = ("import pendulab, sys; print(pendulab.__file__); "
            "print(len(pendulab.list_scenarios()))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert str(target) in r.stdout
