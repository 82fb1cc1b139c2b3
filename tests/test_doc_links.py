"""Every link of the docs and the README resolves: an image (`![alt](path)` or
`<img src="path">`) to a file, a link to a local file or folder to one that exists (relative
to the page, as a renderer reads it). The figures live in one folder, docs/img; the ones
sweep_studies.json lists are there too."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)[^)]*\)|<img[^>]*\bsrc=\"([^\"]+)\"")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)[^)]*\)")
FIGURES = ROOT / "docs" / "img"


def _local(target: str) -> bool:
    return not re.match(r"[a-z]+:", target) and not target.startswith("#")


def _targets(pattern):
    for page in PAGES:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)  # code blocks aside
        for match in pattern.finditer(text):
            target = next(group for group in match.groups() if group)
            if _local(target):
                yield page, target.split("#")[0]


IMAGES = sorted({(page.name, target) for page, target in _targets(IMAGE)})


def test_the_docs_show_figures():
    assert len(IMAGES) >= 10, IMAGES  # the walker finds them (16 today)


@pytest.mark.parametrize("page, target", IMAGES)
def test_every_image_link_is_a_file_in_the_figures_folder(page, target):
    base = ROOT if page == "README.md" else ROOT / "docs"
    path = (base / target).resolve()
    assert path.is_file(), f"{page} shows {target}, which is not a file"
    assert path.parent == FIGURES, f"{page} shows {target}, outside docs/img"


def test_every_local_link_resolves():
    broken = sorted({f"{page.name}: {target}" for page, target in _targets(LINK)
                     if target and not (page.parent / target).exists()})
    assert not broken, broken


def test_one_figures_folder():
    assert not (ROOT / "docs" / "figures").exists()
    listed = json.loads((ROOT / "docs" / "sweep_studies.json").read_text())["figures"]
    assert listed and all((ROOT / path).is_file() and (ROOT / path).parent == FIGURES
                          for path in listed), listed
