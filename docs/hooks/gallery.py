"""The gallery: the paper's figures, by number and caption, next to ours.

The paper's images are not part of this project, so each of its figures is described by its
number and what its caption says; ours are drawn by pendulab from the bundled scenarios.
``GALLERY`` is the one list: the page (``gallery_page``, built into the site by
``docs/hooks/site.py``) and the images are both made from it. Run as a script (``make
gallery``) it runs each entry's command and writes ``docs/gallery/<image>``, shrunk to
``WIDTH`` pixels.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
IMAGES = ROOT / "docs" / "gallery"
#: width (px) of a gallery image: readable on the page, small in the repository
WIDTH = 900


@dataclass(frozen=True)
class Figure:
    """One paper figure and the pendulab figure drawn for it."""

    paper: str  # the paper's figure number ("8a")
    caption: str  # what the paper's caption says the figure shows (paraphrased)
    command: tuple[str, ...]  # the pendulab command, without -o
    produces: str  # the file of the command's output folder that is ours
    image: str  # its name under docs/gallery/
    note: str  # what to compare, or where ours differs (docs/errata.md, the README)


GALLERY = (
    Figure("5a", "the solenoid pair's force characteristic over the plunger position: a "
                 "quasi-constant force (QCF), a single peak (SPF) and a double peak (DPF) as "
                 "the coil distance d changes",
           ("run", "fig05_solenoid_force"), "fig05_solenoid_force_distance.png",
           "fig05_distance.png",
           "the reconstructed coil and magnet set: SPF at d = 75 mm, QCF at 83 mm, DPF at "
           "92 mm"),
    Figure("6", "one solenoid's force: the OLF segment and the SPF lobe for several coil "
                "parameters",
           ("run", "fig05_solenoid_force"), "fig05_solenoid_force_single_coil.png",
           "fig06_single_coil.png", "a single coil of the same set"),
    Figure("7b", "the crank-slider: the servo angle alpha(t) that drives the slider along the "
                 "sine, three periods",
           ("run", "fig07_crank_kinematics"), "fig07_crank_kinematics.png",
           "fig07_crank.png",
           "with the paper's geometry alpha(t) is visibly not a sine; the stand's geometry "
           "with the axis a rod length away gives the paper's 'almost a sine'"),
    Figure("8a", "the transient l1(t) of the first pendulum for three static friction "
                 "coefficients mu_i",
           ("run", "fig08_friction"), "family_l1.png", "fig08a_friction_mu.png",
           "no long stick phases appear with any friction law (README, Fig. 8 findings)"),
    Figure("8b", "the same transient for three viscous friction coefficients d_i",
           ("run", "fig08_friction:viscous"), "family_l1.png", "fig08b_friction_d.png", ""),
    Figure("9", "the orbit diagram l1(omega): 250 stroboscopic projections over omega = "
                "7.9 ... 8.996 rad/s, with the largest Lyapunov exponent lambda1(omega)",
           ("sweep", "fig09_bifurcation"), "orbit_diagram.png", "fig09_orbit_diagram.png",
           "the paper's 250 omegas and 8000 periods, recorded from 6000; lambda1 for every "
           "omega is `--lyapunov` (the README's speeds: 81 s without, 555 s with, on 2 "
           "cores). The agreement is qualitative: "
           "README, Fig. 9 comparison"),
    Figure("10a", "a whale-shaped quasi-periodic Poincare map phi1'(phi1) on the phase-space "
                  "projection, at omega_62 = 8.168 rad/s",
           ("poincare", "fig10_poincare_quasiperiodic"), "poincare.png",
           "fig10a_poincare.png",
           "here omega_62 is a stable period-1 orbit: the stroboscopic points gather "
           "around one point (the axes span thousandths), not a whale-shaped torus"),
    Figure("11a", "a quasi-periodic solution appearing suddenly in the chaotic window, at "
                  "omega_228 = 8.899 rad/s",
           ("poincare", "fig11_poincare_chaotic:window228"), "poincare.png",
           "fig11a_poincare.png", ""),
    Figure("11b", "a chaotic Poincare map l1'(l1) on the phase-space projection at omega_230 = "
                  "8.908 rad/s (lambda1 = 0.045, Kaplan-Yorke dimension 2.7)",
           ("poincare", "fig11_poincare_chaotic"), "poincare.png", "fig11b_poincare.png",
           "lambda1 here is +0.018 ... +0.027 depending on the tolerance (README)"),
    Figure("12", "phi1, phi2, X0, l1, l2 over time for the cable connection m1-m2 (Table 1)",
           ("run", "table1/case02"), "time_histories.png", "fig12_cable_case02.png",
           "Table 1 case II: cable link, coils on"),
    Figure("13", "the same variables for the elastic connection m1-m2 (Table 1)",
           ("run", "table1/case08"), "time_histories.png", "fig13_spring_case08.png",
           "Table 1 case VIII: spring link, coils on"),
)


def _command_text(figure: Figure) -> str:
    return "pendulab " + " ".join(figure.command) + " -o out/gallery"


def gallery_page() -> str:
    """The gallery's markdown: for each paper figure its caption and our figure."""
    out = [
        "# Gallery: the paper's figures next to ours",
        "",
        "The paper's images are not reproduced here; each of its figures is named by its "
        "number and what its caption says. Ours are drawn by pendulab from the bundled "
        "scenarios (`make gallery` redraws every image on this page with the commands "
        "shown). Where the two disagree, the errata ([errata.md](errata.md)) and the "
        "comparison in the README say why.",
        "",
    ]
    for figure in GALLERY:
        out += [
            f"## Paper Fig. {figure.paper}",
            "",
            f"**The paper:** {figure.caption}.",
            "",
            f"**Here:** `{_command_text(figure)}`"
            + (f" ({figure.note})" if figure.note else ""),
            "",
            f"![pendulab's Fig. {figure.paper}](gallery/{figure.image})",
            "",
        ]
    return "\n".join(out)


def _shrink(source: Path, target: Path) -> None:
    from PIL import Image

    with Image.open(source) as image:
        image = image.convert("RGB")
        if image.width > WIDTH:
            image = image.resize((WIDTH, round(image.height * WIDTH / image.width)),
                                 Image.Resampling.LANCZOS)
        # a plot has few colours: a palette keeps it sharp at a third of the size
        image.quantize(colors=256).save(target, optimize=True)


def draw(figures: tuple[Figure, ...] = GALLERY) -> list[Path]:
    """Run each figure's command into a scratch folder and write its image."""
    IMAGES.mkdir(exist_ok=True)
    pendulab = [sys.executable, "-m", "pendulab.cli", "--no-progress"]
    written = []
    with tempfile.TemporaryDirectory() as scratch:
        for i, figure in enumerate(figures):
            outdir = Path(scratch) / str(i)
            subprocess.run([*pendulab, *figure.command, "-o", str(outdir)], check=True)
            produced = next(outdir.rglob(figure.produces))
            _shrink(produced, IMAGES / figure.image)
            written.append(IMAGES / figure.image)
            print(f"wrote: {IMAGES / figure.image}")
    return written


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="*", default=None,
                        help="paper figure numbers to redraw (default: all)")
    args = parser.parse_args()
    chosen = tuple(f for f in GALLERY if args.only is None or f.paper in args.only)
    draw(chosen)
