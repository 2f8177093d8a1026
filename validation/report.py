"""The validation report: one static HTML page with PNG plots next to it, readable offline.

No external script, style sheet or font: the CSS and one small script are inline. The script
checks, once the page has loaded, that every ``<img>`` decoded (``naturalWidth > 0``) and writes
the outcome into ``<body data-images="ok N">`` (or ``"missing a.png b.png"``) and the title,
so a headless browser (``chromium --headless --dump-dom``) can tell whether the page rendered
with its images.

Sections: the agreement table (every backend x scenario, with the horizon used), time-history
overlays and error-in-time curves per scenario, the convergence plots, the speed-accuracy plot
(error against wall time), the orbit-diagram comparison, and the capability matrix (the
capabilities each backend declares, with its own account of what the engine represents
natively and what pendulab adds on top).
"""

from __future__ import annotations

import datetime as _dt
import html
import math
import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from pendulab.validation.suite import ValidationResults, fmt

__all__ = ["write_report"]

COLORS = {"reference": "#000000", "mujoco": "#d62728", "exudyn": "#1f77b4",
          "pymunk": "#2ca02c"}
EXTRA_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
TABLE_METRICS = ("pos_max", "pos_rms", "pos_max_M", "pos_max_m1", "pos_max_m2", "l1_max",
                 "phi1_max", "phi2_max", "cable_drift", "tension_max", "tension_rms",
                 "energy_max", "t_exceed", "pos_max_run", "wall_time")

CSS = """
body{font-family:sans-serif;margin:1.5em;max-width:1400px;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-top:.6em}
table{border-collapse:collapse;font-size:.82em;margin:.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
th{background:#f0f0f0}td.l,th.l{text-align:left}
td.bad{background:#fdd}td.yes{background:#dfd;text-align:center}
td.no{color:#999;text-align:center}img{max-width:100%;border:1px solid #eee;margin:4px 0}
.note{color:#666;font-size:.9em}pre{white-space:pre-wrap;font-size:.85em;background:#f8f8f8;
padding:.5em}
"""

CHECK_JS = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                .map(function (i) { return i.getAttribute('src'); });
  var v = bad.length ? 'missing ' + bad.join(' ') : 'ok ' + imgs.length;
  document.body.setAttribute('data-images', v);
  document.title = document.title + ' [images ' + v + ']';
});
"""


def _color(backend: str, i: int) -> str:
    return COLORS.get(backend, EXTRA_COLORS[i % len(EXTRA_COLORS)])


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


class _Writer:
    """Collects figures as PNG files next to the page."""

    def __init__(self, folder: Path, stem: str) -> None:
        self.folder, self.stem = folder, stem

    def save(self, fig: Figure, name: str) -> str:
        fname = f"{self.stem}-{_slug(name)}.png"
        FigureCanvasAgg(fig)
        fig.savefig(self.folder / fname, dpi=90)
        return fname


def _overlay(sr, w: _Writer, backends: list[str]) -> str:
    variables = ("l1", "phi1", "phi2", "yM")
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axes = fig.subplots(len(variables), 1, sharex=True)
    for ax, v in zip(axes, variables):
        ax.plot(sr.ref.time, sr.ref[v], color="k", lw=2.2, alpha=0.35, label="reference")
        for i, b in enumerate(backends):
            run = sr.runs.get(b)
            if b == "reference" or run is None or run.traj is None:
                continue
            ax.plot(run.traj.time, run.traj[v], color=_color(b, i), lw=0.9, label=b)
        ax.axvline(sr.horizon.t_end, color="gray", ls=":", lw=1)
        unit = sr.ref[v].attrs.get("units", "")
        ax.set_ylabel(f"{v} ({unit})")
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    axes[0].set_title(f"{sr.name}: time histories (dotted: comparison horizon)")
    axes[-1].set_xlabel("t (s)")
    return w.save(fig, f"overlay-{sr.name}")


def _error_curves(sr, w: _Writer, backends: list[str]) -> str:
    from pendulab.validation.metrics import DEFAULT_THRESHOLD, error_in_time

    fig = Figure(figsize=(11, 3.6), layout="constrained")
    ax = fig.subplots()
    drawn = 0
    for i, b in enumerate(backends):
        run = sr.runs.get(b)
        if run is None or run.traj is None:
            continue
        t, e = error_in_time(run.traj, sr.ref)
        e = np.where(e > 0, e, np.nan)  # the reference against itself is exactly zero
        if np.any(np.isfinite(e)):
            ax.semilogy(t, e, color=_color(b, i), lw=1, label=b)
            drawn += 1
    ax.axhline(DEFAULT_THRESHOLD, color="gray", ls="--", lw=1, label="threshold")
    ax.axvline(sr.horizon.t_end, color="gray", ls=":", lw=1, label="horizon")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("largest position error (m)")
    ax.set_title(f"{sr.name}: error in time" + ("" if drawn else " (no nonzero error)"))
    ax.legend(fontsize=8, ncol=5)
    return w.save(fig, f"error-{sr.name}")


def _convergence_plot(res: ValidationResults, w: _Writer) -> str | None:
    studies = [s for s in res.convergence if s.points]
    if not studies:
        return None
    fig = Figure(figsize=(4.2 * len(studies), 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(studies)))
    for ax, st in zip(axes, studies):
        h = np.array([p.value for p in st.points])
        e = np.array([p.error for p in st.points])
        ok = np.isfinite(e) & (e > 0)
        c = _color(st.backend, 0)
        ax.loglog(h[ok], e[ok], "o-", color=c)
        if np.isfinite(st.order) and ok.any():
            h0, e0 = h[ok][0], e[ok][0]
            ax.loglog(h[ok], e0 * (h[ok] / h0) ** st.order, ":", color="gray",
                      label=f"order {st.order:.2f}")
            ax.legend(fontsize=8)
        if np.isfinite(st.floor):
            ax.axhline(st.floor, color=c, ls="--", lw=0.7)
        ax.set_xlabel(st.key.split(".")[-1])
        ax.set_ylabel("largest position error (m)")
        ax.set_title(f"{st.backend}: {st.scenario}", fontsize=9)
    return w.save(fig, "convergence")


def _speed_accuracy(res: ValidationResults, w: _Writer) -> str | None:
    fig = Figure(figsize=(7.5, 5), layout="constrained")
    ax = fig.subplots()
    drawn = False
    for i, b in enumerate(res.backends):
        c = _color(b, i)
        for st in res.convergence:
            if st.backend != b:
                continue
            pts = [(p.wall_time, p.error) for p in st.points
                   if math.isfinite(p.error) and p.error > 0]
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, y, "o-", color=c, label=f"{b} ({st.scenario} refinement)")
                drawn = True
        pts = [(run.metrics.get("wall_time", math.nan), run.metrics.get("pos_max", math.nan))
               for sr in res.scenarios for bb, run in sr.runs.items() if bb == b]
        pts = [(x, y) for x, y in pts if math.isfinite(x) and x > 0 and math.isfinite(y)
               and y > 0]
        if pts:
            x, y = zip(*pts)
            ax.loglog(x, y, "s", mfc="none", color=c, label=f"{b} (scenario runs)")
            drawn = True
    if not drawn:
        return None
    ax.set_xlabel("wall time of the run (s)")
    ax.set_ylabel("largest position error (m)")
    ax.set_title("speed against accuracy")
    ax.legend(fontsize=7)
    return w.save(fig, "speed_accuracy")


def _orbit_plot(oc, w: _Writer) -> str:
    fig = Figure(figsize=(11, 6), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1.4))
    dw = 0.12 * (oc.omegas[1] - oc.omegas[0]) if oc.omegas.size > 1 else 0.0
    for od, c, off, lab in ((oc.ref, "k", -dw, "reference"),
                            (oc.eng, _color(oc.backend, 0), dw, oc.backend)):
        if od is None:
            continue
        xs, ys = [], []
        for om, l1 in zip(od.omegas, od.l1):
            if l1 is not None:
                xs.append(np.full(l1.size, om + off))
                ys.append(l1)
        if xs:
            a1.plot(np.concatenate(xs), np.concatenate(ys), ".", ms=2.5, color=c, label=lab)
    for om, gr, ge in zip(oc.omegas, oc.gap_ref, oc.gap_eng):
        if gr or ge:
            a1.axvline(om, color="orange", lw=0.8, alpha=0.6)
    a1.set_ylabel("l1 at t0 + nT (m)")
    a1.set_title(f"orbit diagram {oc.scenario}: {oc.backend} against the reference "
                 f"({oc.settings.periods} periods, last {oc.settings.record}; orange: gap)")
    a1.legend(fontsize=8, markerscale=4)
    d = np.where(oc.distance_mean > 0, oc.distance_mean, np.nan)
    if np.any(np.isfinite(d)):
        a2.semilogy(oc.omegas, d, "o-", ms=3, color=_color(oc.backend, 0), label="mean")
        dh = np.where(oc.distance_hausdorff > 0, oc.distance_hausdorff, np.nan)
        a2.semilogy(oc.omegas, dh, "x", ms=4, color="gray", label="Hausdorff")
        a2.legend(fontsize=7)
    a2.set_ylabel("set distance (m)")
    a2.set_xlabel("omega (rad/s)")
    return w.save(fig, f"orbit-{oc.scenario}-{oc.backend}")


def _e(text) -> str:
    return html.escape(str(text))


def _agreement_table(res: ValidationResults) -> str:
    from pendulab.validation.metrics import UNITS

    cols = "".join(f"<th>{_e(m)}<br>({_e(UNITS.get(m, ''))})</th>" for m in TABLE_METRICS)
    rows = []
    for sr in res.scenarios:
        for b, run in sr.runs.items():
            st = run.traj.attrs.get("status") if run.traj is not None else "-"
            cells = "".join(
                f"<td>{_e(fmt(run.metrics.get(m, math.nan)))}</td>" for m in TABLE_METRICS)
            rows.append(f"<tr><td class=l>{_e(sr.name)}</td><td class=l>{_e(b)}</td>"
                        f"<td class=l>{_e(sr.horizon.describe)}</td>{cells}"
                        f"<td class=l>{_e(st)}</td><td class=l>{_e(run.note)}</td></tr>")
    return ("<table><tr><th class=l>scenario</th><th class=l>backend</th>"
            f"<th class=l>horizon</th>{cols}<th class=l>status</th><th class=l>note</th></tr>"
            + "".join(rows) + "</table>")


def _capability_matrix(res: ValidationResults) -> str:
    caps = sorted(set().union(*(c for c, _ in res.capabilities.values())) if
                  res.capabilities else [])
    heads = "".join(f"<th>{_e(b)}</th>" for b in res.capabilities)
    rows = []
    for cap in caps:
        cells = "".join('<td class=yes>&#10003;</td>' if cap in c else '<td class=no>-</td>'
                        for c, _ in res.capabilities.values())
        rows.append(f"<tr><td class=l>{_e(cap)}</td>{cells}</tr>")
    docs = "".join(f"<h3>{_e(b)}</h3><pre>{_e(doc)}</pre>"
                   for b, (_, doc) in res.capabilities.items())
    return (f"<table><tr><th class=l>capability</th>{heads}</tr>{''.join(rows)}</table>"
            f"<p class=note>Each backend's own account of what its engine represents natively "
            f"and what pendulab adds on top:</p>{docs}")


def write_report(results: ValidationResults, path: str | Path) -> Path:
    """Write the report page at ``path`` (``.html``) and its PNGs next to it; returns the
    path. The files appear whole or not at all (staged, then moved)."""
    from pendulab.output import staged_output

    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        from pendulab.scenario import ScenarioError

        raise ScenarioError(f"--report '{path}': expected an .html file name")
    with staged_output(path.parent, merge=True) as stage:
        _write(results, stage / path.name, path.stem)
    return path


def _img(src: str | None, alt: str) -> str:
    return f'<p><img src="{_e(src)}" alt="{_e(alt)}"></p>' if src else ""


def _write(res: ValidationResults, page: Path, stem: str) -> None:
    w = _Writer(page.parent, stem)
    parts = [f"<h1>pendulab validation report</h1><p class=note>written "
             f"{_dt.datetime.now(_dt.UTC).isoformat(timespec='seconds')}; backends: "
             f"{_e(', '.join(res.backends))}; overrides: {_e(res.overrides or 'none')}; "
             f"{'full' if res.full else 'quick (CI)'} studies; wall time "
             f"{res.wall_time:.1f} s</p>"]
    if res.skipped:
        parts.append("<p class=note>" + "<br>".join(
            f"backend {_e(b)} skipped: {_e(why)}" for b, why in res.skipped.items()) + "</p>")
    parts.append("<h2>Agreement with the reference</h2>")
    parts.append("<p class=note>Largest and RMS world-position error of M, m1, m2 over the "
                 "comparison horizon (declared by the scenario, or a few Lyapunov times "
                 "estimated from the reference when the run is chaotic), coordinate, cable-"
                 "length, tension and energy errors, the first time the position error "
                 "exceeds 1e-3 m, and the error over the whole run.</p>")
    parts.append(_agreement_table(res))
    for sr in res.scenarios:
        parts.append(f"<h2>{_e(sr.name)}</h2><p class=note>{_e(sr.scenario.description)}; "
                     f"horizon {_e(sr.horizon.describe)}</p>")
        parts.append(_img(_overlay(sr, w, res.backends), f"time histories {sr.name}"))
        parts.append(_img(_error_curves(sr, w, res.backends), f"error in time {sr.name}"))
    parts.append("<h2>Convergence under timestep refinement</h2>")
    conv = _convergence_plot(res, w)
    parts.append(_img(conv, "convergence") if conv else "<p>No refinement study in this run.</p>")
    rows = "".join(
        f"<tr><td class=l>{_e(s.backend)}</td><td class=l>{_e(s.scenario)}</td>"
        f"<td class=l>{_e(s.key)}</td><td>{_e(fmt(s.order))}</td><td>{_e(fmt(s.floor))}</td>"
        f"<td class=l>{'yes' if s.floor_reached else 'no'}</td>"
        f"<td class=l>{_e(s.note)}</td></tr>" for s in res.convergence)
    if rows:
        parts.append("<table><tr><th class=l>backend</th><th class=l>scenario</th><th class=l>"
                     "knob</th><th>observed order</th><th>error floor (m)</th><th class=l>"
                     f"floor reached</th><th class=l>note</th></tr>{rows}</table>")
    parts.append("<h2>Speed against accuracy</h2>")
    sa = _speed_accuracy(res, w)
    parts.append(_img(sa, "speed against accuracy") if sa else "<p>No timed runs.</p>")
    parts.append("<h2>Orbit diagrams</h2>")
    if not res.orbits:
        parts.append("<p>No orbit-diagram comparison in this run.</p>")
    for oc in res.orbits:
        m = oc.metrics()
        parts.append(_img(_orbit_plot(oc, w), f"orbit diagram {oc.backend}"))
        parts.append(
            f"<p class=note>{_e(oc.backend)}: median set distance "
            f"{_e(fmt(m['orbit_distance_median']))} m, largest {_e(fmt(m['orbit_distance_max']))}"
            f" m; detected period differs at {int(m['orbit_period_mismatch'])} of "
            f"{oc.omegas.size} omegas; one-sided gaps {int(m['orbit_gap_mismatch'])}; wall "
            f"time {oc.wall_ref:.1f} s (reference), {oc.wall_eng:.1f} s ({_e(oc.backend)})</p>")
    parts.append("<h2>Capability matrix</h2>")
    parts.append(_capability_matrix(res))
    body = "\n".join(parts)
    page.write_text(
        "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
        "<title>pendulab validation</title>"
        f"<style>{CSS}</style></head><body data-images=pending>\n{body}\n"
        f"<script>{CHECK_JS}</script></body></html>\n", encoding="utf-8")
