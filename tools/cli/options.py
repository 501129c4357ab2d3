"""Command-line options derived from config dataclasses: each option is written once.

An option that configures a component is a field of that component's frozen config
dataclass. The field gives the option its type (``int``, ``float``, ``str``, ``Path``,
``X | None``, ``Literal[...]`` for choices, ``bool`` for a switch), its default, and its
help: the string literal right under the field (an attribute docstring, as tyro and
Sphinx read them). :class:`Options` names the fields a command exposes, in help order,
adds them to a parser and builds the dataclass back from the parsed arguments::

    IMPORT = Options(ImportConfig, ("mesh", "out", ...), flags={"check_up": "--no-up-check"})
    IMPORT.add(subparser)                  # one add_argument per field
    config = IMPORT.build(args)            # ImportConfig(mesh=args.mesh, ...)

A bool field is a switch: ``--field`` when it defaults to False; when it defaults to True
its flag is named ``--no-...`` in ``flags`` and its doc says what that flag does. A field
of a nested config dataclass is named by its dotted path (``"clipnav.max_steps"``);
its flag is the last part (``--max-steps``). Options that only a command uses (paths,
episode selectors) are plain ``add_argument`` calls in ``tools/cli/main.py``.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import textwrap
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Generic, TypeVar, get_args, get_origin

from clipnav.sim.errors import ConfigError

T = TypeVar("T")

_PLAIN_TYPES: tuple[type, ...] = (int, float, str, Path)


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` of the string literals right under fields of ``cls``."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body if isinstance(tree.body[0], ast.ClassDef) else []
    docs: dict[str, str] = {}
    for stmt, after in zip(body, body[1:], strict=False):
        if (
            isinstance(stmt, ast.AnnAssign)
            and isinstance(stmt.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[stmt.target.id] = inspect.cleandoc(after.value.value)
    return docs


def _field(cls: type, name: str) -> dataclasses.Field[Any]:
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f
    names = [f.name for f in dataclasses.fields(cls)]
    raise ConfigError(f"{cls.__name__} has no field {name!r}; fields: {names}")


def _resolve(cls: type, path: str) -> tuple[type, dataclasses.Field[Any], Any]:
    """The dataclass that owns the last part of ``path``, that field, and its type."""
    owner = cls
    *parents, last = path.split(".")
    for part in parents:
        nested = typing.get_type_hints(owner)[part]
        if not dataclasses.is_dataclass(nested):
            raise ConfigError(f"{owner.__name__}.{part} is not a config dataclass")
        owner = nested  # type: ignore[assignment]  # a dataclass type, checked above
    return owner, _field(owner, last), typing.get_type_hints(owner)[last]


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _argument(hint: Any) -> tuple[type | None, tuple[Any, ...] | None]:
    """(argparse ``type``, ``choices``) for a field type; ``X | None`` is ``X``."""
    if get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        if len(args) == 1:
            hint = args[0]
    if get_origin(hint) is typing.Literal:
        choices = get_args(hint)
        return type(choices[0]), choices
    if hint in _PLAIN_TYPES:
        return hint, None
    raise ConfigError(f"no command-line form for a field of type {hint!r}")


@dataclasses.dataclass(frozen=True)
class Options(Generic[T]):
    """The fields of config dataclass ``cls`` that a command exposes, in help order.

    flags: field path -> flag, where it is not ``--field-name`` (``"mesh"`` for a
    positional; a ``--no-...`` flag for a bool field that defaults to True).
    metavars: field path -> metavar in the help, where not derived from the flag.
    """

    cls: type[T]
    fields: Sequence[str]
    flags: Mapping[str, str] = dataclasses.field(default_factory=dict)
    metavars: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = set(self.flags) - set(self.fields) | set(self.metavars) - set(self.fields)
        if unknown:
            raise ConfigError(f"flags or metavars for unlisted fields {sorted(unknown)}")
        for path in self.fields:
            _resolve(self.cls, path)

    def dest(self, path: str) -> str:
        return path.rsplit(".", 1)[-1]

    def flag(self, path: str) -> str:
        return self.flags.get(path, "--" + self.dest(path).replace("_", "-"))

    def add(self, parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
        """One ``add_argument`` per field: its type, default, choices and help."""
        for path in self.fields:
            owner, f, hint = _resolve(self.cls, path)
            flag, dest = self.flag(path), self.dest(path)
            default = _default(f)
            kwargs: dict[str, Any] = {}
            doc = field_docs(owner).get(f.name)
            if doc is not None:
                kwargs["help"] = doc
            if hint is bool:
                action = "store_false" if default else "store_true"
                parser.add_argument(flag, dest=dest, action=action, **kwargs)
                continue
            kwargs["type"], choices = _argument(hint)
            if choices is not None:
                kwargs["choices"] = choices
            if not flag.startswith("-"):  # positional: required, named by its dest
                parser.add_argument(dest, **kwargs)
                continue
            if default is dataclasses.MISSING:
                kwargs["required"] = True
            else:
                kwargs["default"] = default
            if path in self.metavars:
                kwargs["metavar"] = self.metavars[path]
            elif flag != "--" + dest.replace("_", "-"):
                kwargs["metavar"] = flag.lstrip("-").replace("-", "_").upper()
            parser.add_argument(flag, dest=dest, **kwargs)

    def values(self, args: argparse.Namespace) -> dict[str, Any]:
        """``{field path: parsed value}``."""
        return {path: getattr(args, self.dest(path)) for path in self.fields}

    def build(self, args: argparse.Namespace, **overrides: Any) -> T:
        """``cls`` from the parsed ``args``; ``overrides`` (field paths) win."""
        values = {**self.values(args), **overrides}
        return _construct(self.cls, values)


def _construct(cls: type[T], values: Mapping[str, Any]) -> T:
    """``cls(**top-level values)``, nested dataclasses built from their dotted paths."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for path, value in values.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            top[head] = value
    hints = typing.get_type_hints(cls)
    for head, sub in nested.items():
        top[head] = _construct(hints[head], sub)
    return cls(**top)
