"""recommended_drift (the separation, the first-order hold and the payload restart at once,
docs/drift.md) against the default law: the separation study's runs
(apfc.studies.separation) on every shipped scenario and on `apfc init`'s scenarios of the
example-robot-data arms. What the variant that meets the warm-up's goals costs where the
friction does not drift. Writes the JSON that docs/default-law.md's "recommended_drift"
table is made from.

    python -m apfc.studies.drift_variant [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/drift-variant.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from apfc.studies.separation import Candidate, compare

DRIFT = Candidate("recommended_drift", "recommended_drift", "drift", study="drift-variant")
MARKERS = DRIFT.markers


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], DRIFT)


if __name__ == "__main__":
    raise SystemExit(main())
