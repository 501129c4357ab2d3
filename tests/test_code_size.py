"""Size limits: no function over 60 lines, no class over 250, no module over 400.

Checked by parsing the source (nothing is imported); a definition's size runs from its
first line (decorators included) to its last. To check another folder, add it to
``LIMITED``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LIMITED: tuple[str, ...] = ("navigator",)
"""The folders whose modules keep to the limits."""
MAX_FUNCTION = 60
MAX_CLASS = 250
MAX_MODULE = 400


@dataclass(frozen=True)
class Oversize:
    path: str
    kind: str
    name: str
    lines: int
    limit: int

    def __str__(self) -> str:
        return f"{self.path}: {self.kind} {self.name} has {self.lines} lines (> {self.limit})"


def span(node: ast.AST) -> int:
    """Lines of a definition, decorators included."""
    first = min([node.lineno, *(d.lineno for d in getattr(node, "decorator_list", []))])  # type: ignore[attr-defined]
    return node.end_lineno - first + 1  # type: ignore[attr-defined]


def oversize(path: Path, root: Path = ROOT) -> Iterator[Oversize]:
    """The definitions of ``path`` (and the module itself) over their limits."""
    text = path.read_text(encoding="utf-8")
    rel = str(path.relative_to(root))
    n = len(text.splitlines())
    if n > MAX_MODULE:
        yield Oversize(rel, "module", path.stem, n, MAX_MODULE)
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            kind, limit = "function", MAX_FUNCTION
        elif isinstance(node, ast.ClassDef):
            kind, limit = "class", MAX_CLASS
        else:
            continue
        if span(node) > limit:
            yield Oversize(rel, kind, node.name, span(node), limit)


def modules(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


@pytest.mark.parametrize("folder", LIMITED)
def test_modules_functions_and_classes_keep_to_the_size_limits(folder: str) -> None:
    found = [str(o) for path in modules(folder) for o in oversize(path)]
    assert not found, "\n".join(found)


def test_the_check_finds_an_oversized_function_class_and_module(tmp_path: Path) -> None:
    body = "\n".join(f"        x{i} = {i}" for i in range(MAX_FUNCTION))
    source = f"class Big:\n    def f(self):\n{body}\n" + "\n" * (MAX_MODULE + MAX_CLASS)
    path = tmp_path / "_oversize_probe.py"
    path.write_text(source, encoding="utf-8")
    found = {(o.kind, o.name, o.lines) for o in oversize(path, tmp_path)}
    assert ("function", "f", MAX_FUNCTION + 1) in found
    assert ("module", "_oversize_probe", len(source.splitlines())) in found
    assert not any(kind == "class" for kind, *_ in found)  # 62 lines: within its limit
