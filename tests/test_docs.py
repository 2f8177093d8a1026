"""Every document the repository refers to is in the repository.

Each ``*.md`` name in a tracked text file (``.py``, ``.toml``, ``.md``, ``.json``, ``.cfg``)
must resolve to a file, relative to the referring file's folder or to the repository root; and
where a reference names a section right after it (``docs/physics.md, "Crank drive"``), that
document must have a heading with that title.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
HOOKS = DOCS / "hooks"
SUFFIXES = {".py", ".toml", ".md", ".json", ".cfg"}
SKIP_DIRS = {".git", ".venv", "build", "site", ".cache", "out", "__pycache__", ".pytest_cache",
             ".ruff_cache",
             ".hypothesis"}

#: a file name ending in .md (a path is allowed); URLs are removed before matching
REFERENCE = re.compile(r"(?<![\w./-])([\w./-]*\w\.md)\b")
#: a reference followed by a quoted section title (a capital first): the name in backticks or
#: not, with "'s", in a markdown link's parentheses, after a comma, across a comment line break
SECTION = re.compile(
    r"([\w./-]*\w\.md)`{0,2}(?:'s)?\)?,?[ \t]*(?:\n[ \t]*#[ \t]*)?\"([A-Z][^\"\n]*)\"")
URL = re.compile(r"https?://\S+")


def tracked_files() -> list[Path]:
    """The repository's text files of interest: git's list where there is one."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True, timeout=60).stdout.decode()
        paths = [ROOT / p for p in out.split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        paths = [p for p in ROOT.rglob("*")
                 if not SKIP_DIRS & set(p.relative_to(ROOT).parts[:-1])]
    return sorted(p for p in paths if p.suffix in SUFFIXES and p.is_file())


def _generated_pages() -> set[Path]:
    """The docs site's pages that its hook writes at build time (not files in the tree)."""
    spec = importlib.util.spec_from_file_location("generated_pages", HOOKS / "generated_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return {(DOCS / page).resolve() for page in module.GENERATED_PAGES}


GENERATED = _generated_pages()


def resolve(name: str, referrer: Path) -> Path | None:
    """The document ``name`` refers to: a file beside the referrer or from the root, or a
    generated page of the site. The hooks write pages of docs/ and docs/reference/, so their
    references are read from there too."""
    bases = [referrer.parent, ROOT]
    if referrer.is_relative_to(HOOKS):
        bases += [DOCS, DOCS / "reference"]
    for base in bases:
        candidate = (base / name).resolve()
        if candidate.is_relative_to(ROOT) and (candidate.is_file() or candidate in GENERATED):
            return candidate
    return None


def headings(document: Path) -> set[str]:
    return {m.group(1).strip() for m in re.finditer(r"^#+[ \t]+(.+)$", document.read_text(),
                                                    re.MULTILINE)}


def references(text: str) -> list[str]:
    return REFERENCE.findall(URL.sub("", text))


def test_extractor_finds_paths_names_and_sections():
    md = ".md"  # kept apart so that this file's own scan does not see the examples
    text = (f'see docs/x{md}, "Crank drive"; (y{md}) and `z{md}`\n'
            f"# docs/a{md},\n"
            f'# "Title" https://example.org/x/README{md}')
    assert references(text) == [f"docs/x{md}", f"y{md}", f"z{md}", f"docs/a{md}"]
    assert SECTION.findall(text) == [(f"docs/x{md}", "Crank drive"), (f"docs/a{md}", "Title")]


def test_the_scan_sees_the_documents():
    files = {p.relative_to(ROOT).as_posix() for p in tracked_files()}
    for name in ("README.md", "docs/physics.md", "docs/errata.md", "docs/design.md",
                 "docs/engines.md", "docs/scenarios.md", "pendulab/scenario.py"):
        assert name in files


@pytest.mark.parametrize("path", tracked_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_md_reference_resolves(path):
    text = path.read_text(encoding="utf-8", errors="replace")
    missing = sorted({name for name in references(text) if resolve(name, path) is None})
    assert not missing, f"{path.relative_to(ROOT)} refers to documents not in the repository: "\
                        f"{missing}"
    for name, title in SECTION.findall(URL.sub("", text)):
        document = resolve(name, path)
        if document is not None and document.suffix == ".md" and document.is_file():
            assert title in headings(document), \
                f"{path.relative_to(ROOT)}: {name} has no section {title!r}"
