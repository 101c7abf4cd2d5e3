"""The documentation's links resolve inside the repository (files and section anchors)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.paths import REPO

DOCS = sorted(
    [REPO / "README.md", *REPO.glob("docs/**/*.md"), *REPO.glob("*/README.md")],
    key=lambda p: str(p),
)
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")


def _anchors(md: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    out: set[str] = set()
    in_code = False
    for line in md.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("#"):
            continue
        title = line.lstrip("#").strip().lower()
        slug = re.sub(r"[^\w\- ]", "", title).replace(" ", "-")
        base, k = slug, 1
        while slug in out:
            slug = f"{base}-{k}"
            k += 1
        out.add(slug)
    return out


def _links(md: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)
    return LINK.findall(text)


@pytest.mark.parametrize("md", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_links_resolve_inside_the_repository(md: Path):
    bad = []
    for link in _links(md):
        if re.match(r"[a-z]+://|mailto:", link):
            continue  # external addresses are not checked here
        path, _, anchor = link.partition("#")
        target = (md.parent / path).resolve() if path else md
        if not target.is_relative_to(REPO) or not target.exists():
            bad.append(f"{link}: no such file in the repository")
        elif anchor and target.suffix == ".md" and anchor not in _anchors(target):
            bad.append(f"{link}: no heading #{anchor} in {target.relative_to(REPO)}")
    assert bad == []


def test_docs_name_no_file_outside_the_repository():
    for md in DOCS:
        text = md.read_text()
        assert "../shared" not in text and "/work/" not in text, md
