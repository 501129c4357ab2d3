"""Every command in docs/ and in the command's own hints that runs a navigator names its
scorer, so that none of them loads CLIP's weights without saying so (a first run without
network or cached weights then fails on the weights, in one line: tools/cli/weights_gate.py).

README.md is checked by tests/test_readme.py, which runs its commands."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from clipnav.tools.cli.episodes import RUN_HINT
from clipnav.tools.cli.help import COMMANDS

DOCS = Path(__file__).resolve().parent.parent / "docs"
FENCE = re.compile(r"^```\S*\n(.*?)^```", re.M | re.S)
NAVIGATES = re.compile(r"\bclipnav (run|eval) --")


def commands(text: str) -> list[str]:
    """The shell commands of fenced blocks (continuations joined, comments left out) and
    the inline code spans outside them, whitespace collapsed."""
    out = []
    for body in FENCE.findall(text):
        joined = re.sub(r"\\\n\s*", " ", body)
        out += [
            " ".join(ln.split()) for ln in joined.splitlines() if not ln.strip().startswith("#")
        ]
    out += [" ".join(s.split()) for s in re.findall(r"`([^`]+)`", FENCE.sub("", text))]
    return out


def unnamed(command: str) -> bool:
    """A command that runs a navigator with a scorer, and does not name it."""
    if not NAVIGATES.search(command) or "--help" in command:
        return False
    return "--navigator random" not in command and "--scorer " not in command


def test_the_rule_finds_what_it_should() -> None:
    text = (
        "Run `clipnav eval --scene S --out R`, or:\n```bash\nclipnav run --scene S \\\n"
        "  --episode E --scorer semantic\n# clipnav run --scene S\n```\n"
        "`clipnav eval --navigator random --out R`, `clipnav eval`, `clipnav run --help`\n"
    )
    found = commands(text)
    assert "clipnav run --scene S --episode E --scorer semantic" in found
    assert [c for c in found if unnamed(c)] == ["clipnav eval --scene S --out R"]


@pytest.mark.parametrize("doc", sorted(DOCS.glob("*.md")), ids=lambda p: p.name)
def test_every_documented_navigator_run_names_its_scorer(doc: Path) -> None:
    assert [c for c in commands(doc.read_text()) if unnamed(c)] == []


def test_every_hint_of_the_command_names_its_scorer() -> None:
    for name in ("run", "eval"):
        assert not unnamed(COMMANDS[name][1]), name
    assert "--scorer semantic" in RUN_HINT
