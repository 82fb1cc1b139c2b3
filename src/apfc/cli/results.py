"""`apfc results`: docs/results.md from the JSON that `apfc reproduce` writes."""

from __future__ import annotations

import sys
from pathlib import Path

from apfc.cli._common import check_writable_file

NAME = "results"
HELP = "write the results page (docs/results.md) from reproduce JSON files"
COMMAND = "apfc results docs/results/*.json --out docs/results.md"


def add_arguments(parser) -> None:
    parser.add_argument("json", nargs="+", metavar="JSON",
                        help="JSON documents written by `apfc reproduce --json`")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="the Markdown file to write (default: standard output)")


def run(args) -> int:
    from apfc.studies import results_doc

    out = check_writable_file(args.out, "--out") if args.out else None
    documents = results_doc.load(args.json)
    # The shipped JSON regenerates docs/results.md by COMMAND; a user's, by its own line.
    command = COMMAND if results_doc.shipped(documents) else \
        "apfc results " + " ".join(args.json) + (f" --out {args.out}" if args.out else "")
    text = results_doc.render(documents, command)
    if out is None:
        sys.stdout.write(text)
    else:
        Path(out).write_text(text)
        print(f"wrote {out}")
    return 0
