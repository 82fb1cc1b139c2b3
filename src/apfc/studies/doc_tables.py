"""Tables generated into a docs page between a pair of HTML comment markers, so the prose
around them stays hand-written and the numbers come from a study's JSON."""

from __future__ import annotations

from pathlib import Path


def replace_between(text: str, markers: tuple[str, str], body: str) -> str:
    """`text` with what lies between the markers replaced by `body`. A text without the
    begin marker is returned unchanged; one with the begin marker but not the end raises."""
    begin, end = markers
    if begin not in text:
        return text
    head, rest = text.split(begin, 1)
    if end not in rest:
        raise ValueError(f"{begin!r} has no matching {end!r}")
    _, tail = rest.split(end, 1)
    return head + begin + "\n" + body + "\n" + end + tail


def write_between(page: Path, markers: tuple[str, str], body: str) -> bool:
    """Rewrite the table of `page` in place; False (and nothing written) when the page or
    its begin marker is missing."""
    page = Path(page)
    if not page.is_file() or markers[0] not in page.read_text():
        return False
    page.write_text(replace_between(page.read_text(), markers, body))
    return True
