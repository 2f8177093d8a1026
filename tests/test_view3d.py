"""The interactive 3-D view: one self-contained HTML file (meshcat's static export) that plays
in headless Chromium, whose time slider moves the scene to the trajectories' positions, with
several backends overlaid; and its command line."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from devtools import Page

from pendulab.cli import main
from pendulab.trajectory import write_trajectory
from pendulab.view3d import scene_frames, write_view3d

FPS = 30.0


DURATION = 0.4  # s


@pytest.fixture(scope="module")
def validation():
    """A validation run of the reference and MuJoCo: its trajectories are what the report's
    3-D view overlays, and what the other tests view."""
    from pendulab.validation.suite import run_validation

    return run_validation(["engine_agreement:quick"], "reference,mujoco",
                          {"simulation.t_end": DURATION}, verbose=False)


@pytest.fixture(scope="module")
def runs(validation):
    from pendulab.validation.report import scenario_views

    views = scenario_views(validation)
    assert list(views) == ["engine_agreement:quick"]
    return views["engine_agreement:quick"]


@pytest.fixture(scope="module")
def page_file(runs, tmp_path_factory):
    return write_view3d(runs, tmp_path_factory.mktemp("v3d") / "view.html", fps=FPS)


def test_one_self_contained_file(page_file):
    text = page_file.read_text()
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text)  # all inline
    assert "MeshCat.Viewer" in text
    assert [p.name for p in page_file.parent.iterdir()] == [page_file.name]


def test_frames_hold_the_last_sample_of_a_shorter_run(runs):
    short = runs["mujoco"].isel(time=slice(0, 20))
    times, frames = scene_frames({"reference": runs["reference"], "mujoco": short}, FPS)
    assert times[0] == 0.0 and times[-1] == pytest.approx(DURATION)
    m1 = frames["mujoco"]["m1"]
    np.testing.assert_allclose(m1[-1], [short.x1.values[-1], 0.0, -short.y1.values[-1]])


def _m1(page, label):
    return np.array(page.eval(
        f"viewer.scene_tree.find(['meshcat', '{label}', 'm1']).object.position.toArray()"))


def _time_slider(page):
    return page.eval("""(() => {
        const li = Array.from(document.querySelectorAll('li.cr')).find(
            li => (li.querySelector('.property-name') || {}).textContent === 'time');
        const r = li.querySelector('.slider').getBoundingClientRect();
        return [r.left, r.top, r.width, r.height];
    })()""")


def _button(page, name):
    return page.eval(f"""(() => {{
        const li = Array.from(document.querySelectorAll('li.cr.function')).find(
            li => li.querySelector('.property-name').textContent === '{name}');
        const r = li.getBoundingClientRect();
        return [r.left + r.width / 2, r.top + r.height / 2];
    }})()""")


def _differs(a: bytes, b: bytes) -> float:
    import io

    from PIL import Image

    x = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), float)
    y = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), float)
    return float(np.mean(np.any(np.abs(x - y) > 30, axis=2)))


def test_plays_and_the_time_slider_moves_the_scene(page_file, runs):
    with Page(1200, 800) as page:
        page.open(page_file)
        page.wait_for("typeof viewer !== 'undefined' && viewer.animator.duration > 0")
        duration = page.eval("viewer.animator.duration")
        assert duration == pytest.approx(DURATION, abs=1 / FPS)
        # it plays on opening, once, and stops at the end
        page.wait_for("viewer.animator.time >= viewer.animator.duration - 1e-6", timeout=30)
        end_m1 = _m1(page, "reference")
        before = page.screenshot()
        left, top, width, height = _time_slider(page)
        page.click(left + 0.25 * width, top + height / 2)  # a quarter of the way along
        page.wait_for("viewer.animator.time < 0.5 * viewer.animator.duration")
        t = page.eval("viewer.animator.time")
        assert 0.15 * duration < t < 0.35 * duration
        time.sleep(0.3)  # the next animation frame renders the moved scene
        after = page.screenshot()
        assert _differs(before, after) > 1e-4  # the scene on the screen changed
        assert np.linalg.norm(_m1(page, "reference") - end_m1) > 1e-3
        for label, ds in runs.items():
            m1 = _m1(page, label)
            want = [np.interp(ds.time.values[0] + t, ds.time.values, ds.x1.values), 0.0,
                    -np.interp(ds.time.values[0] + t, ds.time.values, ds.y1.values)]
            # keyframes every 1/FPS s, interpolated linearly between them
            np.testing.assert_allclose(m1, want, atol=5e-3)
        # play from the start: the time advances by itself
        page.click(*_button(page, "reset"))
        page.click(*_button(page, "play"))
        start = page.eval("viewer.animator.time")
        page.wait_for(f"viewer.animator.time > {start} + 0.05", timeout=10)


def test_cli_overlays_trajectory_files(runs, tmp_path, capsys):
    files = []
    for name, ds in runs.items():
        files.append(write_trajectory(ds, tmp_path / f"{name}.nc"))
    out = tmp_path / "view.html"
    assert main(["view3d", *map(str, files), "-o", str(out)]) == 0
    assert f"wrote: {out}" in capsys.readouterr().out
    text = out.read_text()
    assert "pendulab-legend" in text and ">reference</li>" in text and ">mujoco</li>" in text


def test_cli_refuses_a_file_that_is_no_trajectory(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    assert main(["view3d", str(bad), "-o", str(tmp_path / "v.html")]) == 2
    assert "error: trajectory" in capsys.readouterr().err
    assert not (tmp_path / "v.html").exists()


def test_report_links_the_engines_overlaid_view(validation, tmp_path):
    from pendulab.validation.report import write_report

    report = write_report(validation, tmp_path / "report.html", views=True)
    links = re.findall(r"<a href='([^']+)'>interactive 3-D view</a>", report.read_text())
    assert links == ["report_3d_engine_agreement_quick.html"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([report.name, *links])
    view = (tmp_path / links[0]).read_text()
    assert ">reference</li>" in view and ">mujoco</li>" in view
