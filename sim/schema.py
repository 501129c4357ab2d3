"""File schemas: strict pydantic models, and one-line errors that name the file, the
item and the field.

Every file clipnav reads (scene.json, episodes files, grounder run directories, results)
is checked on read by a model built on :class:`Strict`: types are not coerced (``true``
is not a number, ``"7.0"`` is not a number, ``42`` is not a string), floats are finite,
unknown keys are refused where a file has a fixed shape. :func:`validate` turns
pydantic's ``ValidationError`` into the caller's :class:`ClipNavError` with one line::

    DIR/episodes.json: episode 'house_001' (episodes[1]): field goal.position[2]:
    Input should be a finite number, got nan

(on one line). :func:`check_version` refuses a format version from the future by name.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, Generic, TypeVar

from clipnav.sim.errors import ClipNavError
from pydantic import BaseModel, ConfigDict, Field, RootModel, ValidationError

M = TypeVar("M", bound=BaseModel)
T = TypeVar("T")
Loc = tuple[str | int, ...]
ItemOf = Callable[[Loc], tuple[str, Loc]]
"""Maps an error location to (the item's name, the field's location inside the item)."""

MAX_SHOWN = 60
"""Characters of a bad value shown in a message."""


class Strict(BaseModel):
    """A file's fixed shape: no coercion, no unknown keys, immutable."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


class StrictOpen(BaseModel):
    """Strict types, but unknown keys are kept (files that others extend)."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True)


class RootList(RootModel[list[T]], Generic[T]):
    """A file that is a JSON list of items (``RootList[ItemModel]``), strict and immutable;
    the items are at ``.root``."""

    model_config = ConfigDict(strict=True, frozen=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
"""A finite number (an int is a number; a bool or a string is not)."""
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0.0)]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0.0)]
Unit = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]
"""A score or threshold in [0, 1]."""
Name = Annotated[str, Field(min_length=1)]
Point2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
"""(x, y) metres."""
Point3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
"""(x, y, z) metres."""
Size3 = Annotated[list[NonNegative], Field(min_length=3, max_length=3)]
"""Full box size (sx, sy, sz) metres."""


def dotted(loc: Sequence[str | int]) -> str:
    """``("goal", "position", 2)`` -> ``goal.position[2]``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def shown(value: Any) -> str:
    """A bad value as a message shows it: repr, one line, at most MAX_SHOWN characters."""
    text = repr(value).replace("\n", " ")
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


def problem(source: str, item: str, field: str, message: str) -> str:
    """The one line of every schema error: ``SOURCE: ITEM: field FIELD: MESSAGE``."""
    parts = [source] + ([item] if item else []) + ([f"field {field}"] if field else [])
    return ": ".join([*parts, message]).replace("\n", " ")


def _message(error: Any) -> str:
    msg = str(error["msg"])
    if error["type"] == "missing":
        return "is required but missing"
    if error["type"] == "extra_forbidden":
        return "is not a field of this file (a typo?)"
    return f"{msg}, got {shown(error.get('input'))}"


def one_line(exc: ValidationError, source: str, item_of: ItemOf | None = None) -> str:
    """The first problem of ``exc`` as one line naming ``source``, the item and the field,
    with how many more problems there are."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    loc: Loc = tuple(first["loc"])
    item, rest = item_of(loc) if item_of is not None else ("", loc)
    more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
    return problem(source, item, dotted(rest), _message(first)) + more


def validate(
    model: type[M],
    data: Any,
    *,
    source: str | Path,
    error: type[ClipNavError],
    item_of: ItemOf | None = None,
) -> M:
    """``data`` checked against ``model``; ``error`` with :func:`one_line` if it fails."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(one_line(exc, str(source), item_of)) from None


def read_json(path: Path, error: type[ClipNavError], what: str = "file") -> Any:
    """The parsed JSON of ``path``; ``error`` names the file when it cannot be read or
    parsed (one line, the OS reason or the JSON position)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{path} is not a UTF-8 text {what}: {exc.reason} at byte {exc.start}"
        ) from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{path} is not valid JSON: {exc}") from None


def check_version(
    data: dict[str, Any], supported: int, *, source: str | Path, error: type[ClipNavError]
) -> int:
    """``data["version"]`` (1 when absent): an int from 1 to ``supported``; a version from
    the future is refused by name."""
    version = data.get("version", 1)
    if type(version) is not int or version < 1:
        raise error(
            problem(str(source), "", "version", f"must be an int >= 1, got {shown(version)}")
        )
    if version > supported:
        raise error(
            f"{source}: format version {version} is newer than this clipnav reads (versions "
            f"1 to {supported}); upgrade clipnav to read it"
        )
    return version


def expect_object(data: Any, source: str | Path, error: type[ClipNavError], what: str) -> None:
    """``error`` unless ``data`` is a JSON object (a file that is a list, a number...)."""
    if not isinstance(data, dict):
        raise error(f"{source} is not a {what}: it holds a JSON {_json_type(data)}, not an object")


def check_header(
    data: Any,
    fmt: str,
    supported: int,
    *,
    source: str | Path,
    error: type[ClipNavError],
    what: str,
    called: str | None = None,
) -> int:
    """The opening checks of every clipnav JSON file; returns its version. ``data`` is a
    JSON object (else "SOURCE is not a WHAT: it holds ..."), its ``format`` is ``fmt`` (else
    "SOURCE is not CALLED (format ..., expected ...)", CALLED "a WHAT" unless given) and its
    version one this clipnav reads (:func:`check_version`)."""
    expect_object(data, source, error, what)
    if data.get("format") != fmt:
        raise error(
            f"{source} is not {called or 'a ' + what} (format {shown(data.get('format'))}, "
            f"expected {fmt!r})"
        )
    return check_version(data, supported, source=source, error=error)


def _json_type(value: Any) -> str:
    names = {list: "list", str: "string", bool: "boolean", int: "number", float: "number"}
    return "null" if value is None else names.get(type(value), type(value).__name__)


def items_named(key: str, kind: str, data: Any, id_field: str = "id") -> ItemOf:
    """An :data:`ItemOf` for a file whose ``key`` is a list of objects with an ``id``:
    ``(key, 3, "goal", ...)`` -> ``("<kind> 'ID' (key[3])", ("goal", ...))``."""

    def item_of(loc: Loc) -> tuple[str, Loc]:
        if len(loc) >= 2 and loc[0] == key and isinstance(loc[1], int):
            items = data.get(key) if isinstance(data, dict) else None
            entry = items[loc[1]] if isinstance(items, list) and loc[1] < len(items) else None
            ident = entry.get(id_field) if isinstance(entry, dict) else None
            return _item_name(kind, ident, f"{key}[{loc[1]}]"), loc[2:]
        return "", loc

    return item_of


def list_items_named(kind: str, data: Any, id_field: str = "id") -> ItemOf:
    """An :data:`ItemOf` for a file that is a list of objects with an ``id``:
    ``(3, "heading")`` -> ``("<kind> 'ID' ([3])", ("heading",))``."""

    def item_of(loc: Loc) -> tuple[str, Loc]:
        if loc and isinstance(loc[0], int):
            entry = data[loc[0]] if isinstance(data, list) and loc[0] < len(data) else None
            ident = entry.get(id_field) if isinstance(entry, dict) else None
            return _item_name(kind, ident, f"[{loc[0]}]"), loc[1:]
        return "", loc

    return item_of


def _item_name(kind: str, ident: Any, where: str) -> str:
    """``episode 'x' (episodes[3])``; an int id as it is (``episode 7 (...)``); no usable id:
    the place alone."""
    if isinstance(ident, str) or (isinstance(ident, int) and not isinstance(ident, bool)):
        return f"{kind} {ident!r} ({where})"
    return where
