"""The HTML report: offline, every image present, every landed backend shown, and it renders
in headless Chromium with all its images decoded.

Chromium comes from the test set-up (Debian: ``apt-get install -y chromium``). Without it the
browser test skips, except under CI (environment variable ``CI`` set), where it fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile

import pytest
from pendulab.validation.bifurcation import OrbitSettings
from pendulab.validation.report import write_report
from pendulab.validation.suite import run_validation

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A report over every loadable backend: one short scenario, a refinement study, a small
    orbit diagram (4 omegas x 6 periods: the page, not the physics, is tested here)."""
    res = run_validation(["engine_agreement:quick", "convergence:engine_agreement:quick",
                          "orbit:engine_agreement"], "all", {},
                         orbit_settings=OrbitSettings(7.9, 8.996, 4, 6, 3), verbose=False)
    path = write_report(res, tmp_path_factory.mktemp("rep") / "report.html")
    return res, path


def _img_srcs(text: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', text)


def test_report_is_offline_and_complete(report):
    res, path = report
    text = path.read_text()
    srcs = _img_srcs(text)
    assert len(srcs) >= 5  # overlay, error curve, convergence, speed-accuracy, orbit
    for s in srcs:
        assert not re.match(r"[a-z]+:", s), s  # relative: no URL scheme, no network
        f = path.parent / s
        assert f.is_file() and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", s
    assert not re.search(r"<(link|script)[^>]+(href|src)=", text)  # all CSS/JS inline
    assert "http://" not in text and "https://" not in text
    for b in res.backends:
        assert f"<td class=l>{b}</td>" in text, b  # a row of the agreement table
        assert f"<th>{b}</th>" in text, b  # a column of the capability matrix
    for section in ("Agreement with the reference", "Convergence under timestep refinement",
                    "Speed against accuracy", "Orbit diagrams", "Capability matrix"):
        assert section in text


def test_report_needs_an_html_name(report, tmp_path):
    import pendulab

    with pytest.raises(pendulab.ScenarioError, match="html"):
        write_report(report[0], tmp_path / "report.pdf")
    assert not list(tmp_path.iterdir())  # no partial output


def _browser() -> str | None:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def test_report_renders_in_headless_chromium(report):
    res, path = report
    exe = _browser()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (apt-get install -y chromium)")
        pytest.skip("chromium is not installed (apt-get install -y chromium); set CI to "
                    "make this a failure")
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", "--virtual-time-budget=15000",
             "--dump-dom", path.resolve().as_uri()],
            capture_output=True, text=True, timeout=180)
    dom = proc.stdout
    assert proc.returncode == 0, proc.stderr[-2000:]
    m = re.search(r'data-images="([^"]*)"', dom)
    assert m, "page did not load: " + dom[:500]
    n = len(_img_srcs(path.read_text()))
    assert m.group(1) == f"ok {n}", m.group(1)
    for b in res.backends:
        assert b in dom
