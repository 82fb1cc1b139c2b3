"""The composite filter's signals linear between samples (`composite_signal_hold =
"first_order"`, docs/method.md (9.3a)) against the default law, which holds them: the
separation study's runs (apfc.studies.separation) on every shipped scenario and on
`apfc init`'s scenarios of the example-robot-data arms, the field set in each scenario's
own [controllers.adaptive] table. Writes the JSON that docs/default-law.md's "The composite
filter between samples" table is made from.

    python -m apfc.studies.signal_hold [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/signal-hold.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from apfc.controllers import variants
from apfc.studies.separation import Candidate, compare

FIRST_ORDER_HOLD = Candidate("recommended_first_order_hold", "recommended", "first-order hold",
                             variants.FIRST_ORDER_HOLD, study="signal-hold")
MARKERS = FIRST_ORDER_HOLD.markers


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], FIRST_ORDER_HOLD)


if __name__ == "__main__":
    raise SystemExit(main())
