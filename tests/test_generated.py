"""The checked-in generated equations equal a fresh sympy derivation (no drift)."""

from pendulab.models import derivation


def test_generated_code_matches_derivation():
    fresh = derivation.generate()
    current = derivation.GENERATED.read_text()
    assert fresh == current, (
        "models/generated/equations.py differs from the derivation: run "
        "`python -m pendulab.models.derivation` and commit the result")
