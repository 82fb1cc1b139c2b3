"""The composite regression with the reference as its instrument (`composite_regression =
"instrument"`, docs/method.md (9.5e)) against the default law's least squares: the
separation study's runs (apfc.studies.separation) on every shipped scenario and on `apfc
init`'s scenarios of the example-robot-data arms. What the instrument, which keeps the
measured velocity's noise out of the gain's rows, costs and gives where the friction does
not drift. Writes the JSON that docs/default-law.md's "The reference as the regression's
instrument" table is made from.

    python -m apfc.studies.composite_instrument [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/composite-instrument.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from apfc.studies.separation import Candidate, compare

INSTRUMENT = Candidate("instrument", "recommended", "instrument",
                       fields={"composite_regression": "instrument"},
                       study="composite-instrument")
MARKERS = INSTRUMENT.markers


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], INSTRUMENT)


if __name__ == "__main__":
    raise SystemExit(main())
