"""What the outputs are as files: readable by the group where the umask says so (the atomic
writers' temporary files and staging folders otherwise stay 0600/0700), no staging path
stored in them, ``long_name`` and ``units`` on every variable of every netCDF output and no
dot in a variable name (the swept key is kept in ``scenario_key``)."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import pendulab
from pendulab.cli import main
from pendulab.netcdf_meta import check_metadata, missing_metadata
from pendulab.output import atomic_path, current_umask, staged_output, write_text_atomic
from pendulab.scenario import load_scenario, parse_overrides
from pendulab.trajectory import write_trajectory


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_current_umask_reads_without_changing(umask):
    assert current_umask() == 0o022
    os.umask(0o027)
    assert current_umask() == 0o027


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
def test_outputs_follow_the_umask(tmp_path, umask, mask):
    os.umask(mask)
    f = write_text_atomic(tmp_path / "a.txt", "x")
    assert _mode(f) == 0o666 & ~mask
    with atomic_path(tmp_path / "b.bin", suffix=".bin") as tmp:
        tmp.write_bytes(b"1")
    assert _mode(tmp_path / "b.bin") == 0o666 & ~mask
    with staged_output(tmp_path / "out") as stage:
        (stage / "c.txt").write_text("y")
        write_text_atomic(stage / "d.txt", "z")
    assert _mode(tmp_path / "out") == 0o777 & ~mask
    assert _mode(tmp_path / "out" / "c.txt") == 0o666 & ~mask
    assert _mode(tmp_path / "out" / "d.txt") == 0o666 & ~mask


@pytest.mark.parametrize("backend", ["reference", "mujoco"])
def test_trajectory_nc_says_what_every_variable_is(tmp_path, backend):
    sc = load_scenario("engine_agreement:friction_solenoid",
                       parse_overrides(["simulation.t_end=0.1"]))
    path = write_trajectory(pendulab.simulate(sc, backend=backend), tmp_path / "t.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert missing_metadata(ds) == []
        assert ds["phi1_dot"].attrs["units"] == "rad/s"
        assert "slider" in ds["X0"].attrs["long_name"]


def test_check_metadata_names_what_is_missing():
    ds = xr.Dataset({"a": ("x", [1.0], {"units": "m"})},
                    coords={"x.y": ("x", [0.0], {"long_name": "x", "units": "1"})})
    with pytest.raises(ValueError, match=r"\['a'\].*\['x.y'\]"):
        check_metadata(ds, "test.nc")


def _all_described(path: Path) -> xr.Dataset:
    ds = xr.load_dataset(path, engine="h5netcdf")
    assert missing_metadata(ds) == [], path
    assert not [n for n in ds.variables if "." in str(n)], path
    return ds


def test_orbit_diagram_nc(tmp_path):
    out = tmp_path / "sweep"
    assert main(["sweep", "fig09_bifurcation:quick", "--values", "8.0:8.1:2", "--lyapunov",
                 "--set=sweep.periods=4", "--set=sweep.record_from=2",
                 "--set=lyapunov.transient=1", "--executor", "serial", "-o", str(out),
                 "--no-progress"]) == 0
    ds = _all_described(out / "orbit_diagram.nc")
    omega = ds["excitation_omega"]
    assert omega.attrs["scenario_key"] == "excitation.omega"
    assert omega.attrs["units"] == "rad/s"
    assert ds["l1"].attrs["units"] == "m" and ds["lyapunov"].attrs["units"] == "1/s"
    assert ds["chain"].attrs["long_name"]
    assert (out / "orbit_diagram.png").exists()


def test_poincare_and_lyapunov_nc(tmp_path):
    base = ["fig10_poincare_quasiperiodic:quick", "--set=sweep.periods=6",
            "--set=sweep.record_from=3", "--set=lyapunov.transient=1", "--no-progress"]
    assert main(["poincare", *base, "-o", str(tmp_path / "p")]) == 0
    ds = _all_described(tmp_path / "p" / "poincare.nc")
    assert ds["section_t"].attrs["units"] == "s"
    assert main(["lyapunov", *base, "-o", str(tmp_path / "l")]) == 0
    ds = _all_described(tmp_path / "l" / "lyapunov.nc")
    assert ds["exponents"].attrs["units"] == "1/s"


def test_demo_files_name_the_video_not_the_staging_folder(tmp_path, monkeypatch):
    """The demo renders and tracks inside its staging folder, which is renamed afterwards:
    summary.json and tracks.nc name the video relative to the output folder."""
    import pendulab.backends.mujoco.render as render
    import pendulab.vision as vision
    from pendulab.demo import video_round_trip

    def fake_render(scenario, path, **kw):
        Path(path).write_bytes(b"")
        return {"video": path, "frames": 3}

    def fake_track(video, **kw):
        return xr.Dataset({"u_m1": ("time", np.zeros(3), {"long_name": "u", "units": "px"})},
                          coords={"time": ("time", np.arange(3.0),
                                           {"long_name": "time", "units": "s"})},
                          attrs={"video": str(video)})

    monkeypatch.setattr(render, "render_video", fake_render)
    monkeypatch.setattr(vision, "track_video", fake_track)
    stage = tmp_path / ".out.1234.partial"
    stage.mkdir()
    summary = video_round_trip(load_scenario("engine_agreement:quick"), stage, seconds=0.1)
    assert summary["video"] == "rig.mp4"
    assert str(stage) not in json.dumps(summary)
    with xr.open_dataset(stage / "tracks.nc", engine="h5netcdf") as ds:
        assert ds.attrs["video"] == "rig.mp4"
