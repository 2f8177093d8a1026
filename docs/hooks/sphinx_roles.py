"""A griffe extension for the API page (``mkdocs.yml``, mkdocstrings' ``extensions``): the
package's docstrings name code with Sphinx roles (``:class:`Scenario```), which markdown
shows verbatim; this turns each role into inline code (``Scenario``, or the last part of a
``~a.b.C`` name, as Sphinx shows it)."""

from __future__ import annotations

import re
from typing import Any

import griffe

#: ``:role:`target``` with an optional ``~`` (show only the last dotted part)
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role turned into a markdown code span."""
    def code(match: re.Match) -> str:
        target = match.group(2)
        return f"`{target.rsplit('.', 1)[-1] if match.group(1) else target}`"
    return ROLE.sub(code, text)


class SphinxRoles(griffe.Extension):
    """Rewrites the roles of every docstring griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
