"""``pendulab view``: MuJoCo's interactive viewer with pendulab's forces.

No test machine has a display, so the window itself is not opened here; what is tested is the
one-line refusal without a display and the stepping loop the viewer is driven by, run headless
for N frames against the MuJoCo backend on a scenario with every force pendulab adds
(excitation, pulley friction, solenoid).
"""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.cli import EXIT_USER_ERROR, main
from pendulab.live_view import display_available, drive, frame_positions, live_run
from pendulab.registry import get_backend
from pendulab.scenario import load_scenario, parse_overrides

FORCED = "engine_agreement:friction_solenoid"


def test_display_detection():
    assert not display_available({}, "linux")
    assert display_available({"DISPLAY": ":0"}, "linux")
    assert display_available({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert display_available({}, "darwin")


def test_view_without_display_is_one_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["view", "engine_agreement:quick"]) == EXIT_USER_ERROR
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no display"), err


def test_view_help_names_speed(capsys):
    with pytest.raises(SystemExit):
        main(["view", "--help"])
    assert "--speed" in capsys.readouterr().out


def test_stepping_loop_matches_the_backend():
    """N viewer frames, one output interval each, land on the backend's samples."""
    sc = load_scenario(FORCED, parse_overrides(["simulation.t_end=0.2"]))
    assert sc.coils.enabled and sc.friction.model != "none"
    frames = 10
    dt = sc.simulation.dt_output
    syncs = []
    positions = []
    with live_run(sc) as live:
        positions.append(frame_positions(live))

        def sync():
            syncs.append(live.time)
            positions.append(frame_positions(live))

        n = drive(live, sync=sync, is_running=lambda: True, frame_dt=dt, frames=frames,
                  speed=None)
        forces = live.run.forces
        assert forces.F_em != 0.0 and forces.T_R != 0.0  # the solenoid and friction act
    assert n == frames and len(syncs) == frames
    t = sc.simulation.t_start + dt * np.arange(frames + 1)
    np.testing.assert_allclose(syncs, t[1:], rtol=0, atol=1e-12)
    ref = get_backend("mujoco").simulate(sc, t_eval=t)
    want = np.stack([ref[k].values for k in ("xM", "yM", "x1", "y1", "x2", "y2")], axis=1)
    # the same prepared run stepped by the same advance: equal up to rounding
    np.testing.assert_allclose(np.array(positions), want, rtol=0, atol=1e-9)


def test_stepping_stops_at_the_scenario_end():
    sc = load_scenario("engine_agreement:quick", parse_overrides(["simulation.t_end=0.1"]))
    with live_run(sc) as live:
        n = drive(live, sync=lambda: None, is_running=lambda: True, frame_dt=0.03,
                  frames=100, speed=None)
        assert live.status == "completed"
        assert live.time == pytest.approx(sc.simulation.t_end, abs=1e-12)
    assert n == 3  # 0.03, 0.06, 0.09; the last step to 0.1 ends the run


@pytest.mark.slow  # a fresh interpreter with MuJoCo's viewer: ~20 s on 2 shared cores
def test_the_viewer_opens_on_a_virtual_display():
    """Under Xvfb (.ci/system-deps.sh installs it) the real viewer window opens, runs 30
    frames with pendulab's forces and closes."""
    import os
    import shutil
    import subprocess
    import sys

    if shutil.which("xvfb-run") is None:
        if os.environ.get("CI"):
            pytest.fail("xvfb-run is not installed (.ci/system-deps.sh installs it)")
        pytest.skip("xvfb-run is not installed (apt-get install -y xvfb xauth)")
    script = ("from pendulab.live_view import view; from pendulab.scenario import "
              f"load_scenario; print('status', view(load_scenario('{FORCED}'), frames=30))")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-c",
                        script], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "status running" in r.stdout  # 30 frames of 1/60 s: before the scenario's end
