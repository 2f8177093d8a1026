"""The pages the docs hook (``site.py``) generates at build time, by their path in the site.
A module of names only, so that ``tests/test_docs.py`` can count links to them as resolved
without importing mkdocs or pendulab."""

from __future__ import annotations

SCENARIO_KEYS = "reference/scenario-keys.md"
ENGINE_OPTIONS = "reference/engine-options.md"
SCENARIO_LIST = "reference/scenarios.md"
GALLERY = "gallery.md"
RESULTS = "results.md"

GENERATED_PAGES = (SCENARIO_KEYS, ENGINE_OPTIONS, SCENARIO_LIST, GALLERY, RESULTS)
