"""The composite filter of second order (`composite_filter = "second_order"`,
docs/method.md (9.3b)) against the default law's first order: the separation study's runs
(apfc.studies.separation) on every shipped scenario and on `apfc init`'s scenarios of the
example-robot-data arms. What the filter that keeps the velocity's noise out of the
payload's regressors costs and gives where the friction does not drift. Writes the JSON that
docs/default-law.md's "The composite filter's order" table is made from.

    python -m apfc.studies.filter_order [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/filter-order.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from apfc.studies.separation import Candidate, compare

SECOND_ORDER = Candidate("second_order_filter", "recommended", "second order",
                         fields={"composite_filter": "second_order"}, study="filter-order")
MARKERS = SECOND_ORDER.markers


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], SECOND_ORDER)


if __name__ == "__main__":
    raise SystemExit(main())
