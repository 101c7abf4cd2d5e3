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


def _blocks(md: Path) -> list[tuple[str, str]]:
    """(language, text) of every fenced code block."""
    return re.findall(r"```(\w*)\n(.*?)```", md.read_text(encoding="utf-8"), flags=re.S)


def test_formats_examples_load_and_are_what_the_tools_give(tmp_path):
    import json

    from execution.cmd_label import read_pairs
    from execution.report import check_report
    from planner.ltl import evaluate, parse
    from planner.plan import PlanResult
    from planner.scene import load_scene
    from planner.validate import validate_plan
    from planner.visibility import label_pairs
    from planner.world import World

    blocks = _blocks(REPO / "docs" / "formats.md")
    assert [lang for lang, _ in blocks] == ["toml", "json", "json", "json", "json"]
    (tmp_path / "s.toml").write_text(blocks[0][1])
    scene = load_scene(tmp_path / "s.toml")
    (tmp_path / "pairs.json").write_text(blocks[1][1])
    entries, pairs = read_pairs(tmp_path / "pairs.json", scene.dimensions)
    documented = json.loads(blocks[2][1])
    labels = label_pairs(World(scene), pairs, workers=1)
    assert [
        {"a": e["a"], "b": e["b"], **lab.to_json()} for e, lab in zip(entries, labels)
    ] == documented
    plan = json.loads(blocks[3][1])
    PlanResult.from_json(plan, file="docs/formats.md")
    assert plan["scene"] == scene.name and validate_plan(scene, plan) == []
    report = json.loads(blocks[4][1])
    assert check_report(report) == []
    trace = [{a: v[i] for a, v in report["atoms"].items()} for i in range(len(report["ticks"]))]
    assert evaluate(parse(report["formula"]), trace) == (report["verdict"] == "SATISFIED")
