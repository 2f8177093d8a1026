"""The one error type a user can cause.

Every error that bad input can provoke (a scenario key or value, a scenario an engine cannot
run, a video or marker file, a sweep store, a render setting, a baselines file, a command-line
argument) derives from :class:`UserError`. The command line (``pendulab.cli.main``) turns it
into one ``error:`` line and exit code 2; anything else is a bug and keeps its traceback.

This module imports nothing from the package, so every layer (``models/`` included) can raise
these errors without an import cycle.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["UserError", "ScenarioError"]


class UserError(Exception):
    """A problem the user can fix; the message names the field (or file) and the value."""


class ScenarioError(UserError):
    """A problem with a scenario: its message names the key and the offending value."""


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``candidates`` to a mistyped ``word``,
    or ``""`` when none is close."""
    close = difflib.get_close_matches(word, list(candidates), n=3)
    if not close:
        return ""
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"
