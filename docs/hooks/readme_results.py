"""The site's results page: the README's results sections, so that the numbers live in one
file (the README, where the tests that recompute them point) and the site shows the same
text."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: the README's sections the page holds, in this order (its results, then its limitations)
SECTIONS = (
    "Engines against the reference",
    "Nonlinear dynamics: Figs. 9-11 next to the paper",
    "Actuators and friction: what the paper's Figs. 5, 7, 8 and Table 1 give here",
    "The paper's errata and the choices made",
    "The reference model and its checks",
    "Validation and the regression gate",
    "Capability matrix",
    "Open work and known limitations",
)


def readme_sections(text: str) -> dict[str, str]:
    """The README's ``## `` sections by title (each with its heading)."""
    parts = re.split(r"^(?=## )", text, flags=re.MULTILINE)[1:]
    return {part.split("\n", 1)[0][3:].strip(): part for part in parts}


def results_page(readme: Path = ROOT / "README.md") -> str:
    """The page's markdown; links into docs/ are rewritten to the site's own pages."""
    sections = readme_sections(readme.read_text())
    missing = [title for title in SECTIONS if title not in sections]
    if missing:
        raise KeyError(f"README.md has no section {missing[0]!r} (docs/hooks/readme_results.py)")
    body = "".join(sections[title] for title in SECTIONS)
    body = body.replace("](docs/", "](")
    return ("# Results\n\nThe README's results, as measured (each claim about a result is "
            "recomputed by a test; the commands that measured the speeds are named beside "
            "them).\n\n" + body)
