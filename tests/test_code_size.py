"""Size limits of the code (docs/ARCHITECTURE.md): no function over 60 lines, no class
over 250, no module over 400, in the folders listed here. Measured with ``ast`` from the
first line of a definition (its decorators excluded) to its last."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS: tuple[str, ...] = ("navigator", "tools")
"""The folders whose modules keep to the limits; add one here to check it too."""
MAX_FUNCTION, MAX_CLASS, MAX_MODULE = 60, 250, 400
KNOWN: dict[str, str] = {}
"""Oversized items allowed for now, with the reason; each must still be oversized."""


def oversized(folder: Path) -> dict[str, int]:
    """``"path"`` (module) or ``"path::name"`` (function, class) -> lines, for every item
    of the ``.py`` files under ``folder`` that is over its limit."""
    out: dict[str, int] = {}
    for path in sorted(folder.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) > MAX_MODULE:
            out[rel] = len(text.splitlines())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                limit = MAX_CLASS if isinstance(node, ast.ClassDef) else MAX_FUNCTION
                lines = (node.end_lineno or node.lineno) - node.lineno + 1
                if lines > limit:
                    out[f"{rel}::{node.name}"] = lines
    return out


@pytest.mark.parametrize("folder", FOLDERS)
def test_no_item_over_its_limit(folder: str) -> None:
    found = oversized(ROOT / folder)
    assert {k: v for k, v in found.items() if k not in KNOWN} == {}


def test_known_exceptions_are_still_needed() -> None:
    found = {k: v for folder in FOLDERS for k, v in oversized(ROOT / folder).items()}
    assert sorted(k for k in KNOWN if k not in found) == []


def test_the_measure_counts_by_hand(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    body = "\n".join(f"    x{i} = {i}" for i in range(60))  # def line + 60 = 61 lines
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "m.py").write_text(f"def long():\n{body}\n\n\ndef short():\n    pass\n")
    assert oversized(tmp_path / "pkg") == {"pkg/m.py::long": 61}
