"""The HTML report: one self-contained file whose first screen answers the question (a verdict
per engine against the baselines, the settings each engine ran at, a short table), that
renders in headless Chromium at 1400 px without overflow or broken image; the verdicts, the
colours and the demo's overlay behind it.

Chromium comes from the test set-up (Debian: ``apt-get install -y chromium``). Without it the
browser test skips, except under CI (environment variable ``CI`` set), where it fails.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import subprocess
import tempfile

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pendulab.colors import BACKEND_COLORS, backend_color
from pendulab.validation.orbit_presets import OrbitSettings
from pendulab.validation.report import plain_text, report_verdicts, run_settings, write_report
from pendulab.validation.suite import run_validation
from pendulab.validation.verdict import (
    FAIL,
    NO_BASELINE,
    PASS,
    engine_verdicts,
    entry_verdict,
    verdict_line,
)

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
WIDTH, FOLD = 1400, 900  # px: the window a colleague opens the report in, and its first screen


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A report over every loadable backend: one short scenario, a refinement study, a small
    orbit comparison (2 omegas x 2 passes x 5 periods: the page, not the physics, is tested
    here)."""
    res = run_validation(["engine_agreement:quick", "convergence:engine_agreement:quick",
                          "orbit:engine_agreement"], "all", {},
                         orbit_settings=OrbitSettings(8.05, 8.2, 2, 5, 4, settle=50),
                         verbose=False)
    path = write_report(res, tmp_path_factory.mktemp("rep") / "report.html")
    return res, path


def _img_srcs(text: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', text)


def _engines(res) -> list[str]:
    return [b for b in res.backends if b != "reference"]


def test_report_is_one_self_contained_file(report):
    res, path = report
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # nothing beside it
    text = path.read_text()
    srcs = _img_srcs(text)
    assert len(srcs) >= 5  # error curve, overlay, convergence, speed-accuracy, orbit
    for s in srcs:
        assert s.startswith("data:image/png;base64,"), s[:60]
        assert base64.b64decode(s.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r"<(link|script|iframe)[^>]+(href|src)=", text)  # CSS/JS inline
    assert not re.search(r"(href|src)=[\"'](?!data:|#)", text)  # no file or URL reference
    assert "http://" not in text and "https://" not in text


def test_first_screen_answers_the_question(report):
    res, path = report
    text = path.read_text()
    first = text[:text.index("<h2>")]  # everything before the first section heading
    verdicts = re.findall(r"data-verdict='([^']+)' data-backend='([^']+)'", first)
    assert sorted(b for _, b in verdicts) == sorted(_engines(res))  # one each, no reference
    assert {status for status, _ in verdicts} <= {PASS, FAIL, NO_BASELINE}
    for b in _engines(res):
        label = run_settings(res, b).label
        assert "timestep" in label and label in first, (b, label)
    assert "data-backend='reference'" not in text  # the truth is not compared with itself
    for unit_heading in ("position error, max", "tension error, max", "wall time"):
        assert unit_heading in first
    # the horizon once per scenario, in its group row, not in every engine's row
    assert first.count("compared over") == len(res.scenarios)
    assert "never" in first  # t_exceed of a run whose error stayed under 1 mm
    assert "<details>" in first  # the details are folded under the short table


def test_only_sections_with_content_and_plain_notes(report):
    res, path = report
    text = path.read_text()
    assert "No refinement study" not in text and "No orbit-diagram" not in text
    for h in ("Convergence under timestep refinement", "Speed against accuracy",
              "Orbit diagrams", "Backends"):
        assert f"<h2>{h}</h2>" in text
    visible = re.sub(r"<script>.*?</script>", "", text, flags=re.S)
    assert "``" not in visible and ":class:`" not in visible and ":mod:`" not in visible
    assert "represents natively" in visible


def test_outlying_tension_error_is_explained(report):
    res, path = report
    text = path.read_text()
    tension = {b: res.scenarios[0].runs[b].metrics["tension_max"] for b in _engines(res)}
    worst = max(tension, key=tension.get)
    others = sorted(v for b, v in tension.items() if b != worst)
    if not others or tension[worst] <= 100 * others[len(others) // 2]:
        pytest.skip("no engine's tension error stands out in this run")
    remark = re.search(r"<p class=remark id='remark-1'>(.*?)</p>", text, flags=re.S)
    assert remark and worst in remark.group(1) and "sample" in remark.group(1)
    assert "href='#remark-1'" in text  # the number in the table points at its account


def test_report_needs_an_html_name(report, tmp_path):
    import pendulab

    with pytest.raises(pendulab.ScenarioError, match="html"):
        write_report(report[0], tmp_path / "report.pdf")
    assert not list(tmp_path.iterdir())  # no partial output


def test_report_verdict_follows_the_baselines(report, tmp_path):
    res, _ = report
    b = _engines(res)[0]
    measured = res.measured()
    tight = {b: {e: {m: v / 10 for m, v in metrics.items() if m == "pos_max"}
                 for (bb, e), metrics in measured.items() if bb == b}}
    v = report_verdicts(res, tight)[b]
    assert v.status == FAIL and v.worst.metric == "pos_max"
    assert v.worst.margin == pytest.approx(10.0)
    assert report_verdicts(res, {})[b].status == NO_BASELINE
    page = write_report(res, tmp_path / "r.html", baselines={}).read_text()
    assert "NO BASELINE" in page and ">PASS<" not in page
    missing = write_report(res, tmp_path / "m.html", baselines=tmp_path / "none.toml")
    assert "none.toml (not found" in missing.read_text()


@given(value=st.floats(1e-12, 1e3), threshold=st.floats(1e-12, 1e3))
def test_an_error_fails_exactly_beyond_its_threshold(value, threshold):
    v = entry_verdict("e", "s", {"pos_max": value}, {"e": {"s": {"pos_max": threshold}}})
    assert v.status == (FAIL if value > threshold else PASS)
    assert v.worst.margin == pytest.approx(value / threshold)


def test_higher_is_better_metric_and_missing_thresholds():
    base = {"e": {"s": {"t_exceed": 4.5, "pos_max": 1e-5}}}
    v = entry_verdict("e", "s", {"t_exceed": 2.0, "pos_max": 1e-6}, base)
    assert v.status == FAIL and v.worst.metric == "t_exceed"
    assert v.worst.margin == pytest.approx(2.25)
    held = entry_verdict("e", "s", {"t_exceed": 5.0, "pos_max": 4e-6}, base)
    assert held.status == PASS and held.worst.metric == "pos_max"  # t_exceed: fixed margin
    gap = entry_verdict("e", "s", {"t_exceed": 5.0, "pos_max": 1e-6, "energy_max": 1e-6},
                        base)
    assert gap.status == NO_BASELINE and gap.missing == "energy_max"
    worse = entry_verdict("e", "s", {"t_exceed": 5.0, "pos_max": 1e-4, "energy_max": 1e-6},
                          base)
    assert worse.status == FAIL  # a regression is a failure, missing thresholds or not
    one = {"e": {"s": {"pos_max": 1e-5}}}
    vs = engine_verdicts({("e", "s"): {"pos_max": 1e-6}, ("e", "t"): {"pos_max": 1e-6}}, one)
    assert vs["e"].status == NO_BASELINE and vs["e"].uncovered == ("t",)
    assert verdict_line(vs) == "verdict: e NO BASELINE (1 of 2 entries)"
    ok = engine_verdicts({("e", "s"): {"pos_max": 4.1e-6}}, one)
    assert verdict_line(ok) == "verdict: e PASS (worst pos_max 0.41 of baseline)"


def test_plain_text_drops_rst_markup():
    doc = ("Uses ``rig.xml`` and :func:`~pendulab.models.geometry.positions`, "
           ":class:`the scene <pendulab.backends.pymunk.scene.Scene>` and *stiff* springs.")
    assert plain_text(doc) == ("Uses rig.xml and positions, the scene and stiff springs.")


def test_one_colour_per_backend():
    colours = list(BACKEND_COLORS.values())
    assert len(set(colours)) == len(colours)
    assert backend_color("my_engine") == backend_color("my_engine")
    assert backend_color("my_engine") not in colours


def test_demo_overlay_states_settings_in_backend_colours(report):
    from matplotlib.colors import to_hex

    from pendulab.demo import overlay_figure

    res, _ = report
    sr = res.scenarios[0]
    runs = {"reference": sr.ref, **{b: sr.runs[b].traj for b in _engines(res)}}
    settings = {b: run_settings(res, b).label for b in runs}
    fig = overlay_figure(runs, settings)
    for ax in fig.axes:
        for line in ax.get_lines():
            name = line.get_label().split(" ")[0]
            assert to_hex(line.get_color()) == backend_color(name), line.get_label()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for b in _engines(res):
        assert f"{b} ({settings[b]})" in labels
    assert "accurate options" in fig.axes[0].get_title()


def _browser() -> str | None:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def _dump_dom(path) -> str:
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
             f"--window-size={WIDTH},{FOLD}", "--dump-dom", path.resolve().as_uri()],
            capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_report_renders_in_headless_chromium_with_verdicts_above_the_fold(report):
    res, path = report
    dom = _dump_dom(path)
    body = re.search(r"<body([^>]*)>", dom)
    assert body, "page did not load: " + dom[:500]
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))
    n = len(_img_srcs(path.read_text()))
    assert attrs.get("images") == f"ok {n}", attrs.get("images")  # no broken image
    assert 0 < int(attrs["scroll-width"]) <= WIDTH  # no horizontal overflow
    shown = {}
    for item in attrs["verdicts"].split(";"):
        backend, status, bottom = item.rsplit(":", 2)
        shown[backend] = (status, int(bottom))
    assert sorted(shown) == sorted(_engines(res))
    for backend, (status, bottom) in shown.items():
        assert status in (PASS, FAIL, NO_BASELINE)
        assert bottom <= FOLD, (backend, bottom)  # on the first screen
