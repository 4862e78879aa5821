"""The README and docs/: every relative link resolves (file and heading anchor), and the README's command
table keeps one short line per command."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def anchors(page: Path) -> set[str]:
    """GitHub's heading anchors of a Markdown page: lowercased, punctuation dropped, spaces as hyphens."""
    out = set()
    for line in page.read_text().splitlines():
        if line.startswith("#"):
            text = line.lstrip("#").strip().lower()
            out.add(re.sub(r"\s", "-", re.sub(r"[^\w\- ]", "", text)))
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    for target in LINK.findall(page.read_text()):
        if target.startswith(("http://", "https://", "mailto:")):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        assert file.exists(), f"{page.name}: {target} -> no such file"
        if anchor and file.suffix == ".md":
            assert anchor in anchors(file), f"{page.name}: {target} -> no heading #{anchor}"


def test_the_readme_command_table_is_one_short_line_per_command():
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Command line") :]
    section = section[: section.index("\n## ", 5)]
    rows = [line for line in section.splitlines() if line.startswith("| `covlm")]
    assert len(rows) >= 20 and max(len(r) for r in rows) <= 200
    assert all("docs/" in r for r in rows)  # each row points to its page
