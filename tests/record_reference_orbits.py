"""Record tests/data/reference_orbits.npz, the numbers tests/test_system.py compares with:

    .venv/bin/python tests/record_reference_orbits.py [--write]

Prints, per key, the largest difference of today's numbers from the recorded ones; with
``--write`` replaces the file. Only for a change that legitimately moves the last bits (the
generated equations' arithmetic): a refactoring must leave them as they are.
"""

from __future__ import annotations

import sys

import numpy as np
from test_system import RECORDED, RECORDED_FILE, orbit_numbers, section_numbers


def main(argv: list[str]) -> int:
    numbers = orbit_numbers(RECORDED["omegas"]) | section_numbers()[0]
    for key, value in numbers.items():
        diff = np.max(np.abs(np.asarray(value, dtype=float) - RECORDED[key]))
        print(f"{key:26s} max |new - recorded| = {diff:.3e}")
    if "--write" in argv:
        np.savez(RECORDED_FILE, **numbers)
        print(f"wrote {RECORDED_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
