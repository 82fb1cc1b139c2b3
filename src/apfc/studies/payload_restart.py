"""m^ and I^ restarting their information at each payload event (`composite_payload_restart
= true`, docs/method.md (9.5d)) against the default law: the separation study's runs
(apfc.studies.separation) on every shipped scenario and on `apfc init`'s scenarios of the
example-robot-data arms, the field set in each scenario's own [controllers.adaptive] table.
Only the soak (and pick_and_place) has payload events; elsewhere the two laws are the same
run, which the table shows as a ratio of 1. Writes the JSON that docs/default-law.md's
"The payload restarted at known events" table is made from.

    python -m apfc.studies.payload_restart [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/payload-restart.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from apfc.controllers import variants
from apfc.studies.separation import Candidate, compare

RESTART = Candidate("recommended_payload_restart", "recommended", "restart",
                    variants.PAYLOAD_RESTART, study="payload-restart")
MARKERS = RESTART.markers


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], RESTART)


if __name__ == "__main__":
    raise SystemExit(main())
