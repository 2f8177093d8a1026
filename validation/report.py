"""The validation report: one self-contained HTML file that answers "does each engine
reproduce the reference?", readable offline and sendable by mail.

The first screen holds the answer: one verdict per engine (PASS / FAIL against the checked-in
baselines, :mod:`.verdict`, with its worst metric and margin), the settings each engine ran
at (its resolved options) and a short table of the key metrics per scenario, with units, the
comparison horizon stated once per scenario. Below: remarks the numbers call for, every
metric (folded in ``<details>``), the figures per scenario, and only those of the refinement
study, speed-accuracy and orbit-diagram sections that this run has content for, then what
each backend represents natively (its own account, as plain text).

Everything is inline: the CSS, the figures (PNG as ``data:`` URIs) and one small script. The
script checks, once the page has loaded, that every image decoded (``naturalWidth > 0``),
and writes into ``<body>`` what a headless browser (``chromium --headless --dump-dom``) needs
to test the page: ``data-images`` ("ok N" or "missing ..."), ``data-scroll-width`` (px) and
``data-verdicts`` (``backend:STATUS:bottom`` per verdict, separated by ``;``, bottom in px
from the page top).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pendulab.colors import backend_color
from pendulab.validation import report_figures as figs
from pendulab.validation.metrics import DEFAULT_THRESHOLD, UNITS
from pendulab.validation.report_orbits import orbit_section
from pendulab.validation.settings import EngineSettings, engine_settings
from pendulab.validation.suite import ValidationResults, fmt
from pendulab.validation.verdict import FAIL, NO_BASELINE, PASS, EngineVerdict, engine_verdicts

__all__ = ["write_report", "report_verdicts", "run_settings", "plain_text", "backend_notes"]

# The first screen's table: (metric, column heading); the rest is folded below it.
KEY_METRICS = (("pos_max", "position error, max"), ("pos_rms", "position error, RMS"),
               ("cable_drift", "cable length drift"), ("tension_max", "tension error, max"),
               ("energy_max", "energy error, max"), ("t_exceed", "error > 1 mm from"),
               ("wall_time", "wall time"))
DETAIL_METRICS = ("pos_max", "pos_rms", "pos_max_M", "pos_max_m1", "pos_max_m2", "l1_max",
                  "l2_max", "phi1_max", "phi2_max", "cable_drift", "tension_max",
                  "tension_rms", "energy_max", "t_exceed", "coverage", "status_match",
                  "pos_max_run", "wall_time")
# An engine whose tension error is this many times the other engines' median gets a remark.
TENSION_OUTLIER = 100.0

CSS = """
:root{--pass:#1a7f37;--fail:#cf222e;--none:#8c6d00;--line:#d8dee4;--muted:#57606a}
*{box-sizing:border-box}
body{font:15px/1.45 system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;
margin:0 auto;padding:18px 28px 40px;max-width:1400px;color:#1f2328}
h1{font-size:1.45em;margin:0 0 2px}h2{font-size:1.15em;margin:1.6em 0 .4em;
border-bottom:1px solid var(--line);padding-bottom:3px}h3{font-size:1em;margin:1em 0 .3em}
.meta,.note{color:var(--muted);font-size:.88em;margin:.2em 0 .6em}
table{border-collapse:collapse;margin:.3em 0 .6em;font-size:.9em}
td,th{border-bottom:1px solid var(--line);padding:4px 10px;text-align:right;vertical-align:top}
th{font-weight:600;background:#f6f8fa;white-space:nowrap}td.l,th.l{text-align:left}
td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
tr.group td{background:#f6f8fa;text-align:left;font-weight:600;border-top:2px solid var(--line)}
tr.group span{font-weight:400;color:var(--muted)}
.badge{display:inline-block;min-width:4.6em;padding:1px 8px;border-radius:10px;color:#fff;
font-weight:700;font-size:.85em;text-align:center;white-space:nowrap}
.PASS{background:var(--pass)}.FAIL{background:var(--fail)}.NONE{background:var(--none)}
.sw{display:inline-block;width:.8em;height:.8em;border-radius:2px;margin-right:6px;
vertical-align:-1px}
td.bad{color:var(--fail);font-weight:600}
table.verdicts td{padding:6px 12px}table.verdicts code{font-size:.92em}
code{font-family:ui-monospace,SFMono-Regular,Menlo,monospace;font-size:.9em;
background:#f6f8fa;padding:0 3px;border-radius:3px}
details{margin:.4em 0}summary{cursor:pointer;color:#0969da}
img{max-width:100%;height:auto;display:block;margin:6px 0}
td.yes{color:var(--pass);text-align:center}td.no{color:#aaa;text-align:center}
.nw{white-space:nowrap}a.flag{color:var(--none);text-decoration:none;font-weight:700}
.remark{border-left:3px solid var(--none);background:#fff8c5;padding:6px 12px;margin:.5em 0}
.notes p{margin:.3em 0}.notes{max-width:70em}
"""

CHECK_JS = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                .map(function (i) { return i.getAttribute('alt'); });
  var v = bad.length ? 'missing ' + bad.join(' | ') : 'ok ' + imgs.length;
  var b = document.body;
  b.setAttribute('data-images', v);
  b.setAttribute('data-scroll-width', String(document.documentElement.scrollWidth));
  var cells = Array.prototype.slice.call(document.querySelectorAll('[data-verdict]'));
  b.setAttribute('data-verdicts', cells.map(function (c) {
    var r = c.getBoundingClientRect();
    return c.getAttribute('data-backend') + ':' + c.getAttribute('data-verdict') + ':' +
      Math.round(r.bottom + window.scrollY);
  }).join(';'));
  document.title = document.title + ' [images ' + v + ']';
});
"""


def _e(text: Any) -> str:
    return html.escape(str(text))


def _is_truth(res: ValidationResults, backend: str) -> bool:
    """The reference compared with itself (no test-only override): every error exactly 0."""
    if backend != "reference":
        return False
    runs = [sr.runs[backend] for sr in res.scenarios if backend in sr.runs]
    return all(r.metrics.get("pos_max_run", math.nan) == 0.0 for r in runs)


def _engines(res: ValidationResults) -> list[str]:
    return [b for b in res.backends if not _is_truth(res, b)]


# --- settings ----------------------------------------------------------------------------

def run_settings(res: ValidationResults, backend: str) -> EngineSettings:
    """The settings ``backend`` ran at in ``res``, resolved on its first scenario (the
    overrides are the same for every entry)."""
    from pendulab.scenario import load_scenario
    from pendulab.validation.suite import split_overrides

    test = split_overrides(res.overrides)[1]
    if res.scenarios:
        truth = res.scenarios[0].scenario
    else:  # studies only: their scenario, with the physics overrides of the run
        name = next(s.scenario for s in [*res.convergence, *res.orbits, *res.continuation])
        truth = load_scenario(name, split_overrides(res.overrides)[0])
    return engine_settings(truth, backend, test)


# --- plain text of the backends' own notes ------------------------------------------------

def plain_text(doc: str) -> str:
    """reStructuredText markup removed: ````x```` -> x, ``:func:`~a.b``` -> b,
    ``:class:`text <target>``` -> text, ``*x*`` -> x."""
    doc = re.sub(r":[a-z]+:`~?([^`<]*?)\s*<[^>]*>`", r"\1", doc)
    doc = re.sub(r":[a-z]+:`~([^`]*)`", lambda m: m.group(1).rsplit(".", 1)[-1], doc)
    doc = re.sub(r":[a-z]+:`([^`]*)`", r"\1", doc)
    doc = re.sub(r"``([^`]*)``", r"\1", doc)
    doc = re.sub(r"`([^`]*)`_?", r"\1", doc)
    return re.sub(r"(?<![\w*])\*([^*\s][^*]*?)\*(?![\w*])", r"\1", doc)


def _paragraphs(doc: str) -> str:
    """Plain text as HTML paragraphs; ``- `` lines as a list."""
    out = []
    for block in re.split(r"\n\s*\n", plain_text(doc).strip()):
        lines = [ln.strip() for ln in block.splitlines() if ln.strip()]
        if lines and lines[0].startswith("- "):
            items, cur = [], []
            for ln in lines:
                if ln.startswith("- ") and cur:
                    items.append(" ".join(cur))
                    cur = []
                cur.append(ln[2:] if ln.startswith("- ") else ln)
            items.append(" ".join(cur))
            out.append("<ul>" + "".join(f"<li>{_e(i)}</li>" for i in items) + "</ul>")
        elif lines:
            out.append(f"<p>{_e(' '.join(lines))}</p>")
    return "".join(out)


# --- tables ------------------------------------------------------------------------------

def _t_exceed(run) -> str:
    """The first time the position error exceeds 1 mm, or "never" within the horizon."""
    pos = run.metrics.get("pos_max", math.nan)
    if math.isfinite(pos) and pos <= DEFAULT_THRESHOLD:
        return "never"
    return f"{fmt(run.metrics.get('t_exceed', math.nan))} s"


def _badge(status: str) -> str:
    css = {PASS: "PASS", FAIL: "FAIL", NO_BASELINE: "NONE"}[status]
    return f"<span class='badge {css}'>{_e(status)}</span>"


def _swatch(backend: str) -> str:
    return (f"<span class=nw><span class=sw style='background:{backend_color(backend)}'>"
            f"</span>{_e(backend)}</span>")


def _worst_text(v: EngineVerdict) -> str:
    if v.status == NO_BASELINE:
        return ("no threshold for " + _e(", ".join(v.uncovered[:3]))
                + (f" and {len(v.uncovered) - 3} more" if len(v.uncovered) > 3 else ""))
    w = v.worst
    if w is None:
        return "-"
    unit = UNITS.get(w.metric, "")
    return (f"<code>{_e(w.metric)}</code> {_e(fmt(w.value))} {_e(unit)} of "
            f"{_e(fmt(w.threshold))} {_e(unit)}: <b>{w.margin:.2g}</b> of its threshold "
            f"<span class=note>({_e(w.entry)})</span>")


def _verdict_table(res: ValidationResults, verdicts: dict[str, EngineVerdict]) -> str:
    rows = []
    for b, v in verdicts.items():
        st = run_settings(res, b)
        more = (f"<details><summary>other options (defaults)</summary>{_e(st.rest_label)}"
                "</details>") if st.rest_label else ""
        rows.append(
            f"<tr><td class=l>{_swatch(b)}</td>"
            f"<td class=l data-verdict='{_e(v.status)}' data-backend='{_e(b)}'>"
            f"{_badge(v.status)}</td><td class=l>{_worst_text(v)}</td>"
            f"<td class=l><code>{_e(st.label)}</code>{more}</td></tr>")
    return ("<table class=verdicts><tr><th class=l>engine</th><th class=l>verdict</th>"
            "<th class=l>worst metric against its baseline</th><th class=l>settings it ran "
            "at</th></tr>" + "".join(rows) + "</table>")


def _entry(verdicts: dict[str, EngineVerdict], backend: str, entry: str
           ) -> tuple[str, set[str]]:
    """(the verdict of one entry of ``backend``, the metrics of it that regressed)."""
    v = verdicts.get(backend)
    for e in v.entries if v else ():
        if e.entry == entry:
            return e.status, {r.metric for r in e.regressions}
    return NO_BASELINE, set()


def _horizon_text(sr) -> str:
    """How long the scenario ran and over which span it is compared, and why (s)."""
    from pendulab.validation.horizon import N_LYAPUNOV

    sim = sr.scenario.simulation
    span = sim.t_end - sim.t_start
    h = sr.horizon
    compared = h.t_end - sim.t_start
    if compared >= span - 1e-9:
        return f"{span:g} s simulated, compared over the whole run"
    why = {"declared": "declared by the scenario",
           "lyapunov": f"{N_LYAPUNOV:g} Lyapunov times of the reference, lambda1 = "
                       f"{h.lambda1:.3g} 1/s: the run is chaotic"}.get(h.source, h.source)
    return f"{span:g} s simulated, compared over the first {compared:.3g} s ({why})"


def _key_table(res: ValidationResults, verdicts: dict[str, EngineVerdict],
               remarks: list[Remark]) -> str:
    engines = _engines(res)
    heads = "".join(f"<th>{_e(h)}<br><span class=note>{_e(UNITS.get(m, ''))}</span></th>"
                    for m, h in KEY_METRICS)
    rows = []
    for sr in res.scenarios:
        runs = [(b, sr.runs[b]) for b in engines if b in sr.runs]
        if not runs:
            continue
        rows.append(f"<tr class=group><td colspan={len(KEY_METRICS) + 3}>{_e(sr.name)} "
                    f"<span>&mdash; {_e(_horizon_text(sr))}</span></td></tr>")
        for b, run in runs:
            status, regressed = _entry(verdicts, b, sr.name)
            cells = []
            for m, _ in KEY_METRICS:
                text = _t_exceed(run) if m == "t_exceed" else fmt(
                    run.metrics.get(m, math.nan))
                ref = [i for i, r in enumerate(remarks, 1)
                       if (r.scenario, r.backend, r.metric) == (sr.name, b, m)]
                flag = "".join(f" <a class=flag href='#remark-{i}' title='see remark {i}'>"
                               f"[{i}]</a>" for i in ref)
                css = "num bad" if m in regressed else "num"
                cells.append(f"<td class='{css}'>{_e(text)}{flag}</td>")
            note = _e(run.note) if run.note else ""
            rows.append(f"<tr><td class=l>{_swatch(b)}</td><td class=l>{_badge(status)}</td>"
                        f"{''.join(cells)}<td class='l note'>{note}</td></tr>")
    if not rows:
        return ""
    return ("<table><tr><th class=l>engine</th><th class=l>verdict</th>" + heads
            + "<th class=l>note</th></tr>" + "".join(rows) + "</table>")


def _detail_table(res: ValidationResults) -> str:
    engines = _engines(res)
    heads = "".join(f"<th>{_e(m)}<br><span class=note>{_e(UNITS.get(m, ''))}</span></th>"
                    for m in DETAIL_METRICS)
    rows = []
    for sr in res.scenarios:
        for b in engines:
            run = sr.runs.get(b)
            if run is None:
                continue
            cells = "".join(f"<td class=num>{_e(fmt(run.metrics.get(m, math.nan)))}</td>"
                            for m in DETAIL_METRICS)
            rows.append(f"<tr><td class=l>{_e(sr.name)}</td><td class=l>{_swatch(b)}</td>"
                        f"{cells}</tr>")
    if not rows:
        return ""
    return ("<details><summary>every metric of every run</summary><div style='overflow-x:"
            "auto'><table><tr><th class=l>scenario</th><th class=l>engine</th>" + heads
            + "</tr>" + "".join(rows) + "</table></div><p class=note>Errors are the largest "
            "(max) or RMS difference from the reference over the comparison horizon: world "
            "positions of M, m1, m2 (m), generalized coordinates, the cable length rebuilt "
            "from the positions, the cable tension at M and the mechanical energy; "
            "t_exceed is the first time the position error exceeds 1 mm (the horizon when it "
            "never does); pos_max_run is the position error over the whole run; wall_time is "
            "the run's own.</p></details>")


def _threshold_table(verdicts: dict[str, EngineVerdict]) -> str:
    rows = []
    for b, v in verdicts.items():
        for e in v.entries:
            reg = "; ".join(f"{r.metric} = {fmt(r.value)} (threshold {r.direction} "
                            f"{fmt(r.threshold)})" for r in e.regressions)
            worst = (f"{e.worst.metric}: {e.worst.margin:.2g}" if e.worst else
                     ("missing: " + e.missing if e.missing else "-"))
            rows.append(f"<tr><td class=l>{_swatch(b)}</td><td class=l>{_e(e.entry)}</td>"
                        f"<td class=l>{_badge(e.status)}</td><td class=l>{_e(worst)}</td>"
                        f"<td class='l bad'>{_e(reg)}</td></tr>")
    if not rows:
        return ""
    return ("<details><summary>verdict of every entry</summary><table><tr><th class=l>engine"
            "</th><th class=l>entry</th><th class=l>verdict</th><th class=l>worst margin</th>"
            "<th class=l>regressions</th></tr>" + "".join(rows) + "</table></details>")


# --- remarks the numbers call for --------------------------------------------------------

@dataclass(frozen=True)
class Remark:
    """A number of the key table that needs words: which one, and the measured account."""

    scenario: str
    backend: str
    metric: str
    text: str


def _tension_remarks(res: ValidationResults) -> list[Remark]:
    """An engine whose tension error stands out from the others', with where it comes from."""
    out = []
    for sr in res.scenarios:
        errs = {b: sr.runs[b].metrics.get("tension_max", math.nan) for b in _engines(res)
                if b in sr.runs and sr.runs[b].traj is not None}
        for b, e in errs.items():
            others = sorted(x for k, x in errs.items() if k != b and math.isfinite(x))
            if not others or not math.isfinite(e):
                continue
            median = others[len(others) // 2]
            if median > 0 and e > TENSION_OUTLIER * median:
                out.append(Remark(sr.name, b, "tension_max", (
                    f"{b} on {sr.name}: tension error {fmt(e)} N, {e / median:.0f} times the "
                    f"other engines' ({fmt(median)} N). " + _tension_diagnosis(sr, b, median))))
    return out


def _tension_diagnosis(sr, backend: str, others: float) -> str:
    """What the tension error is, measured: the sample it comes from, the error elsewhere,
    and, for a soft-constraint engine that declares its impedance (MuJoCo's ``solimp``),
    whether the first sample's tension is the impedance's lower bound times the truth.
    ``others``: the other engines' median tension error (N)."""
    import numpy as np

    from pendulab.validation.metrics import aligned

    traj = sr.runs[backend].traj
    it, ir = aligned(traj, sr.ref, sr.horizon.t_end)
    if it.size < 2:
        return ""
    t_eng, t_ref = traj["tension"].values[it], sr.ref["tension"].values[ir]
    err = np.abs(t_eng - t_ref)
    k = int(np.argmax(err))
    when = float(sr.ref.time.values[ir[k]])
    if k != 0:
        return (f"Its largest error is at t = {when:.3g} s; its RMS is "
                f"{fmt(float(np.sqrt(np.mean(err**2))))} N.")
    rest = float(np.max(err[1:]))
    text = (f"It comes from the first sample alone (t = {when:g} s), where the engine's "
            f"tension is {t_eng[0]:.5g} N against {t_ref[0]:.5g} N ({t_eng[0] / t_ref[0]:.4f} "
            f"of it); from the next sample on the error is at most {fmt(rest)} N"
            + (", like the other engines'." if rest <= 3 * others else
               f" (the other engines: {fmt(others)} N)."))
    solimp = traj.attrs.get("solimp")
    if solimp is not None and t_ref[0] and abs(t_eng[0] / t_ref[0] - float(solimp[0])) < 1e-3:
        text += (f" The ratio is the engine's constraint impedance at zero violation "
                 f"(solimp dmin = {float(solimp[0]):g}): the run starts with the cable exactly "
                 "at its length, where the soft tendon limit carries dmin times the force a "
                 "hard constraint would; the impedance rises to dmax = "
                 f"{float(solimp[1]):g} as the tendon stretches into the impedance width, "
                 "before the next sample.")
    return text


# --- page ----------------------------------------------------------------------------------

def _img(data: bytes | None, alt: str) -> str:
    if not data:
        return ""
    return (f'<img src="data:image/png;base64,{base64.b64encode(data).decode("ascii")}" '
            f'alt="{_e(alt)}">')


def _overlay_caption(sr, res: ValidationResults) -> str:
    worst = max((sr.runs[b].metrics.get("pos_max", math.nan) for b in _engines(res)
                 if b in sr.runs), default=math.nan)
    if math.isfinite(worst) and worst < 1e-4:
        return (f"The engines' lines cover the reference (wide grey line) at this scale: the "
                f"largest position error of any engine is {fmt(worst)} m.")
    return "The reference is the wide grey line under the engines'."


def _convergence_table(res: ValidationResults) -> str:
    rows = "".join(
        f"<tr><td class=l>{_swatch(s.backend)}</td><td class=l>{_e(s.scenario)}</td>"
        f"<td class=l><code>{_e(s.key)}</code></td><td class=num>{_e(fmt(s.order))}</td>"
        f"<td class=num>{_e(fmt(s.floor))}</td><td class=l>"
        f"{'yes' if s.floor_reached else 'no'}</td><td class='l note'>{_e(s.note)}</td></tr>"
        for s in res.convergence)
    return ("<table><tr><th class=l>backend</th><th class=l>scenario</th><th class=l>knob</th>"
            "<th>observed order</th><th>error floor (m)</th><th class=l>floor reached</th>"
            f"<th class=l>note</th></tr>{rows}</table>")


def backend_notes(backend: str) -> str:
    """The backend's own account of what its engine represents natively and what pendulab
    adds, as plain text: the first of its module's, its class's and its package's docstrings
    that speaks of what is native, else the longest of them."""
    import importlib
    import inspect

    from pendulab.registry import get_backend
    from pendulab.validation.convergence import engine_package

    cls = type(get_backend(backend))
    docs = [inspect.getdoc(importlib.import_module(cls.__module__)) or "",
            inspect.getdoc(cls) or "", inspect.getdoc(engine_package(backend)) or ""]
    native = [d for d in docs if "nativ" in d.lower()]
    return plain_text(native[0] if native else max(docs, key=len))


def _capability_section(res: ValidationResults) -> str:
    if not res.capabilities:
        return ""
    caps = sorted(set().union(*(c for c, _ in res.capabilities.values())))
    heads = "".join(f"<th>{_swatch(b)}</th>" for b in res.capabilities)
    rows = "".join(
        f"<tr><td class=l>{_e(cap)}</td>" + "".join(
            "<td class=yes>&#10003;</td>" if cap in c else "<td class=no>&ndash;</td>"
            for c, _ in res.capabilities.values()) + "</tr>" for cap in caps)
    notes = []
    for b in res.capabilities:
        try:
            doc = backend_notes(b)
        except Exception:  # a backend that no longer loads: its recorded account
            doc = plain_text(res.capabilities[b][1])
        if doc.strip():
            notes.append(f"<details><summary>{_swatch(b)}: what the engine represents "
                         f"natively and what pendulab adds</summary><div class=notes>"
                         f"{_paragraphs(doc)}</div></details>")
    return ("<h2>Backends</h2><details><summary>capabilities each backend declares</summary>"
            f"<table><tr><th class=l>capability</th>{heads}</tr>{rows}</table></details>"
            + "".join(notes))


def report_verdicts(res: ValidationResults, baselines: dict) -> dict[str, EngineVerdict]:
    """{engine: verdict} of the engines ``res`` compared with the reference (the reference
    itself only where a test-only override made it differ from the truth)."""
    engines = _engines(res)
    measured = {k: v for k, v in res.measured().items() if k[0] in engines}
    return engine_verdicts(measured, baselines, engines)


def view_file_name(report: Path, scenario: str) -> str:
    """The file name of a scenario's 3-D view written next to ``report``."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in scenario)
    return f"{report.stem}_3d_{safe}.html"


def scenario_views(res: ValidationResults) -> dict[str, dict[str, Any]]:
    """Per scenario of the run, its backends' trajectories (the reference first), the ones a
    3-D view overlays."""
    out: dict[str, dict[str, Any]] = {}
    for sr in res.scenarios:
        runs = {"reference": sr.ref} if sr.ref is not None else {}
        runs.update({b: r.traj for b, r in sr.runs.items()
                     if r.traj is not None and b != "reference"})
        if runs:
            out[sr.name] = runs
    return out


def _page(res: ValidationResults, baselines: dict, baselines_source: str,
          views: dict[str, str] | None = None) -> str:
    verdicts = report_verdicts(res, baselines)
    entries = [sr.name for sr in res.scenarios] + sorted(
        {f"convergence:{s.scenario}" for s in res.convergence}
        | {f"orbit:{o.scenario}" for o in res.orbits}
        | {f"continuation:{c.scenario}" for c in res.continuation})
    when = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<h1>Do the engines reproduce the reference?</h1>",
        f"<p class=meta>pendulab validation, {_e(when)}: {_e(', '.join(entries))}; "
        f"{'full' if res.full else 'quick (CI)'} studies, {res.wall_time:.0f} s wall time; "
        f"overrides: {_e(res.overrides or 'none')}; thresholds from {_e(baselines_source)}. "
        "Truth: the reference backend (the paper's equations, adaptive "
        f"{_e(run_settings(res, 'reference').label)}).</p>"]
    if res.skipped:
        parts.append("<p class=note>" + "<br>".join(
            f"backend {_e(b)} skipped: {_e(why)}" for b, why in res.skipped.items()) + "</p>")
    if verdicts:
        parts.append(_verdict_table(res, verdicts))
        parts.append("<p class=note>Margin: the share of its threshold a metric uses "
                     "(value / threshold for an error; 1 is at the threshold). A verdict "
                     "covers every entry of the run; an entry without a threshold is "
                     "NO BASELINE, not a pass.</p>")
    remarks = _tension_remarks(res)
    parts.append(_key_table(res, verdicts, remarks))
    parts.append(_threshold_table(verdicts))
    parts.append(_detail_table(res))
    if remarks:
        parts.append("<h2>Remarks</h2>" + "".join(
            f"<p class=remark id='remark-{i}'>[{i}] {_e(r.text)}</p>"
            for i, r in enumerate(remarks, 1)))
    for sr in res.scenarios:
        parts.append(f"<h2>{_e(sr.name)}</h2><p class=note>{_e(sr.scenario.description)}; "
                     f"{_e(_horizon_text(sr))}</p>")
        parts.append(_img(figs.error_curves(sr, res.backends, DEFAULT_THRESHOLD),
                          f"error in time {sr.name}"))
        parts.append(_img(figs.overlay(sr, res.backends, "engines at the settings above"),
                          f"time histories {sr.name}"))
        parts.append(f"<p class=note>{_e(_overlay_caption(sr, res))}</p>")
        if views and sr.name in views:
            parts.append(f"<p><a href='{_e(views[sr.name])}'>interactive 3-D view</a> of the "
                         "engines and the reference overlaid (a file next to this report: "
                         "play, time slider)</p>")
    studies = [s for s in res.convergence if s.points or s.note]
    if studies:
        parts.append("<h2>Convergence under timestep refinement</h2>")
        parts.append(_img(figs.convergence(res.convergence), "convergence"))
        parts.append(_convergence_table(res))
    sa = figs.speed_accuracy(res)
    if sa:
        parts.append("<h2>Speed against accuracy</h2>" + _img(sa, "speed against accuracy"))
    parts.append(orbit_section(res.orbits, _img))
    from pendulab.validation.report_continuation import continuation_section

    parts.append(continuation_section(res.continuation, _img))
    parts.append(_capability_section(res))
    body = "\n".join(p for p in parts if p)
    title = "pendulab validation: " + ", ".join(
        f"{b} {v.status}" for b, v in verdicts.items())
    return ("<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
            "<meta name=viewport content='width=device-width, initial-scale=1'>"
            f"<title>{_e(title)}</title><style>{CSS}</style></head>"
            f"<body data-images=pending>\n{body}\n<script>{CHECK_JS}</script></body></html>\n")


def write_report(results: ValidationResults, path: str | Path, *,
                 baselines: dict | str | Path | None = None, views: bool = False) -> Path:
    """Write the report at ``path`` (``.html``, one self-contained file); returns the path.

    ``views``: also write each scenario's interactive 3-D view of the backends overlaid
    (:mod:`pendulab.view3d`) next to the report, as :func:`view_file_name` names it, and
    link it from the scenario's section.

    ``baselines``: the thresholds the verdicts are read against, as loaded by
    :func:`.baselines.load_baselines`, or the path of a baselines file (default: the
    checked-in ``validation/baselines.toml``; a path that does not exist gives every engine
    NO BASELINE, as the page says). The file appears whole or not at all.
    """
    from pendulab.output import staged_output
    from pendulab.validation.baselines import DEFAULT_PATH, load_baselines

    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        from pendulab.scenario import ScenarioError

        raise ScenarioError(f"--report '{path}': expected an .html file name")
    if isinstance(baselines, dict):
        data, source = baselines, "the given baselines"
    elif baselines is not None and not Path(baselines).exists():
        data, source = {}, f"{baselines} (not found: no engine has a baseline)"
    else:
        data = load_baselines(baselines)
        source = str(baselines) if baselines is not None else DEFAULT_PATH.name
    runs = scenario_views(results) if views else {}
    names = {name: view_file_name(path, name) for name in runs}
    text = _page(results, data, source, names)
    with staged_output(path.parent, merge=True) as stage:
        if runs:
            from pendulab.view3d import write_view3d

            for name, trajectories in runs.items():
                write_view3d(trajectories, stage / names[name])
        (stage / path.name).write_text(text, encoding="utf-8")
    return path
