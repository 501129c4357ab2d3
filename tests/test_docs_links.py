"""Every page the README, the docs and the code point at exists."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")
DOC_MENTION = re.compile(r"\bdocs/[A-Za-z0-9_]+\.(?:md|png)\b")
CODE_FOLDERS = ("sim", "navigator", "tools", "clipnav", "tests", ".ci")


def local_links(page: Path) -> list[str]:
    """The relative targets of a page's markdown links, anchors dropped."""
    out = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        out.append(target.split("#", 1)[0])
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_markdown_links_resolve(page: Path) -> None:
    missing = [t for t in local_links(page) if not (page.parent / t).exists()]
    assert missing == [], f"{page.name} links to missing files: {missing}"


def test_code_mentions_of_docs_exist() -> None:
    missing = set()
    for folder in CODE_FOLDERS:
        for path in (ROOT / folder).rglob("*.py"):
            for mention in DOC_MENTION.findall(path.read_text()):
                if not (ROOT / mention).exists():
                    missing.add(f"{path.relative_to(ROOT)}: {mention}")
    assert sorted(missing) == []


def test_link_finder_sees_relative_links_only() -> None:
    page = ROOT / "README.md"
    links = local_links(page)
    assert "docs/METRICS.md" in links
    assert not any(t.startswith("http") for t in links)
