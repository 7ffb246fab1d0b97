"""Declarative schema and validator for YAML case files.

Each parameter is declared once (type, default, bounds, unit, doc). The same
declarations drive validation (``validate``), which fills defaults and
reports the first problem as a one-line ``CaseError`` naming the key path,
and the reference documentation (``schema_docs``).

Building blocks:

* ``Param(type, default, bounds, choices, unit, doc)`` -- a scalar.
* ``Vector(n)`` -- a list of numbers; ``n`` may be ``'dim'`` (the case's
  top-level ``dim``) or ``None`` (any length).
* ``Section({...})`` -- a mapping with fixed keys.
* ``ListOf(item)`` -- a list of sections, scalars or vectors.
* ``Union(variants)`` / ``OneOf`` -- a mapping whose ``type:`` key selects
  which section describes the other keys.
* ``Any()`` -- a free-form mapping.

Overrides: ``set_by_path`` / ``apply_overrides`` implement ``--set
key.path=value`` and ``deep_merge`` merges override mappings whose keys may
be dotted paths.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np
import yaml

__all__ = [
    "REQUIRED", "CaseError", "Open", "POSITIVE", "NON_NEGATIVE", "FRACTION",
    "Param", "Vector", "Section", "ListOf", "Union", "OneOf", "Any",
    "exactly_one_of", "at_most_one_of", "less_than",
    "validate", "schema_docs",
    "parse_key_path", "format_key_path", "parse_value", "parse_override",
    "set_by_path", "apply_overrides", "deep_merge", "load_yaml",
]


# --------------------------------------------------------------------------
# Errors and small value helpers
# --------------------------------------------------------------------------

class _Required:
    """Sentinel: the key has no default and must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()


class CaseError(ValueError):
    """A problem in a case file, reported as one line naming the key path."""

    def __init__(self, path: str, message: str, source: str | None = None):
        self.path = path
        self.message = message
        self.source = source
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f" in {self.source}" if self.source else ""
        at = f" at {self.path}" if self.path else ""
        return f"case error{where}{at}: {self.message}"

    def __reduce__(self):
        # Keeps the error intact when it crosses a process boundary.
        return (CaseError, (self.path, self.message, self.source))

    def with_source(self, source: str | None) -> "CaseError":
        """Copy of this error that also names the file it came from."""
        return CaseError(self.path, self.message, source or self.source)


def show(value) -> str:
    """Render a value the way a user wrote it, short enough for one line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Mapping):
        return "a mapping"
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _index(path: str, i: int) -> str:
    return f"{path}[{i}]"


def _listing(items: Iterable) -> str:
    return ", ".join(str(item) for item in items)


# --------------------------------------------------------------------------
# Bounds
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Open:
    """An exclusive bound: ``bounds=(Open(0), 1)`` means 0 < x <= 1."""

    value: float


POSITIVE = (Open(0), None)
NON_NEGATIVE = (0, None)
FRACTION = (0, 1)


def _bound_parts(bound) -> tuple[float | None, bool]:
    if isinstance(bound, Open):
        return bound.value, True
    return bound, False


def describe_bounds(bounds) -> str:
    """Human form of a bounds pair, e.g. ``> 0 and <= 1``."""
    if bounds is None:
        return ""
    (lo, lo_open), (hi, hi_open) = _bound_parts(bounds[0]), _bound_parts(bounds[1])
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    return " and ".join(parts)


def within_bounds(value: float, bounds) -> bool:
    (lo, lo_open), (hi, hi_open) = _bound_parts(bounds[0]), _bound_parts(bounds[1])
    if lo is not None and (value <= lo if lo_open else value < lo):
        return False
    if hi is not None and (value >= hi if hi_open else value > hi):
        return False
    return True


# --------------------------------------------------------------------------
# Validation context
# --------------------------------------------------------------------------

@dataclass
class Context:
    """Values needed while validating nested nodes (currently the case's dim)."""

    dim: int | None = None


# --------------------------------------------------------------------------
# Nodes
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class DocRow:
    path: str
    type: str
    default: str
    unit: str
    allowed: str
    doc: str


class Node:
    """Base class: a declaration that can validate a value and document itself."""

    default = REQUIRED
    default_doc: str | None = None
    unit = ""
    doc = ""

    @property
    def is_required(self) -> bool:
        return self.default is REQUIRED

    def default_value(self, ctx: Context, path: str = ""):
        default = self.default(ctx) if callable(self.default) else self.default
        return copy.deepcopy(default)

    def validate(self, value, path: str, ctx: Context):
        raise NotImplementedError

    def type_name(self) -> str:
        raise NotImplementedError

    def expected(self) -> str:
        """What a value must look like, for "expected ..." messages."""
        return f"a {self.type_name()}"

    def allowed_text(self) -> str:
        return ""

    def default_text(self) -> str:
        if self.default_doc is not None:
            return self.default_doc
        if self.is_required:
            return "required"
        if callable(self.default):
            return "derived"
        if self.default is None:
            return "unset"
        return _yaml_inline(self.default)

    def doc_rows(self, path: str) -> list[DocRow]:
        return [DocRow(path, self.type_name(), self.default_text(), self.unit,
                       self.allowed_text(), self.doc)]


def _yaml_inline(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=1000).strip().removesuffix("...").strip()


_TYPE_WORDS = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}
_TYPE_NAMES = {float: "number", int: "integer", str: "string", bool: "bool"}


def _coerce_scalar(kind: type, value):
    """Convert ``value`` to ``kind`` or return ``None`` when it does not fit.

    Integers are accepted as numbers and integral numbers as integers (so
    ``steps: 1e5`` works); bools are never numbers, strings never coerce.
    """
    if kind is bool:
        return value if isinstance(value, bool) else None
    if kind is str:
        return value if isinstance(value, str) else None
    if isinstance(value, np.generic) and not isinstance(value, np.bool_):
        value = value.item()  # numpy scalars from programmatic callers
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    if kind is float:
        return None if math.isnan(value) else float(value)
    if kind is int:
        if isinstance(value, int):
            return value
        return int(value) if math.isfinite(value) and value == int(value) else None
    raise TypeError(f"unsupported parameter type {kind!r}")


class Param(Node):
    """A scalar parameter.

    ``keywords`` are string values accepted in place of the typed value, e.g.
    ``Param(float, default='auto', keywords=('auto',))`` for "auto or a
    number". A ``default`` of ``None`` makes the key optional and unset.
    A callable default receives the validation context.
    """

    def __init__(self, type: type, default=REQUIRED, bounds=None, choices=None,
                 unit: str = "", doc: str = "", keywords: Sequence[str] = (),
                 default_doc: str | None = None):
        if type not in _TYPE_WORDS:
            raise TypeError(f"Param type must be one of float, int, str, bool; got {type!r}")
        self.type = type
        self.default = default
        self.bounds = bounds
        self.choices = tuple(choices) if choices is not None else None
        self.keywords = tuple(keywords)
        self.unit = unit
        self.doc = doc
        self.default_doc = default_doc

    def expected(self) -> str:
        words = [_TYPE_WORDS[self.type]] + [repr(k) for k in self.keywords]
        return " or ".join(words)

    def validate(self, value, path: str, ctx: Context):
        if value is None and self.default is None:
            return None
        if isinstance(value, str) and value in self.keywords:
            return value
        coerced = _coerce_scalar(self.type, value)
        if coerced is None:
            raise CaseError(path, f"expected {self.expected()}, got {show(value)}")
        if self.choices is not None and coerced not in self.choices:
            raise CaseError(path, f"{show(value)} is not one of {_listing(self.choices)}")
        if self.bounds is not None and not within_bounds(coerced, self.bounds):
            raise CaseError(path, f"{show(value)} is out of range; allowed: {describe_bounds(self.bounds)}")
        return coerced

    def type_name(self) -> str:
        return " or ".join([_TYPE_NAMES[self.type]] + [repr(k) for k in self.keywords])

    def allowed_text(self) -> str:
        if self.choices is not None:
            return _listing(self.choices)
        return describe_bounds(self.bounds)


class Vector(Node):
    """A list of numbers of length ``n`` (an int, ``'dim'`` or ``None`` = any)."""

    def __init__(self, n: int | str | None = None, default=REQUIRED, bounds=None,
                 unit: str = "", doc: str = "", default_doc: str | None = None):
        if isinstance(n, str) and n != "dim":
            raise ValueError(f"Vector length must be an int, 'dim' or None; got {n!r}")
        self.n = n
        self.default = default
        self.bounds = bounds
        self.unit = unit
        self.doc = doc
        self.default_doc = default_doc

    def _length(self, path: str, ctx: Context) -> int | None:
        if self.n != "dim":
            return self.n
        if ctx.dim is None:
            raise CaseError(path, "vector length follows 'dim', which is not set")
        return ctx.dim

    def validate(self, value, path: str, ctx: Context):
        if value is None and self.default is None:
            return None
        n = self._length(path, ctx)
        what = f"a list of {n} numbers" if n is not None else "a list of numbers"
        items = value.tolist() if isinstance(value, np.ndarray) else value
        if not isinstance(items, (list, tuple)):
            raise CaseError(path, f"expected {what}, got {show(value)}")
        if n is not None and len(items) != n:
            raise CaseError(path, f"expected {what}, got {len(items)}: {show(items)}")
        component = Param(float, bounds=self.bounds)
        return [component.validate(item, _index(path, i), ctx) for i, item in enumerate(items)]

    def expected(self) -> str:
        if self.n == "dim":
            return "a list of numbers, one per dimension"
        return "a list of numbers" if self.n is None else f"a list of {self.n} numbers"

    def type_name(self) -> str:
        return "vector" if self.n is None else f"vector[{self.n}]"

    def allowed_text(self) -> str:
        text = describe_bounds(self.bounds)
        return f"each {text}" if text else ""


class Any(Node):
    """A free-form mapping, passed through unchecked (deep-copied)."""

    def __init__(self, default=None, doc: str = ""):
        self.default = default
        self.doc = doc

    def validate(self, value, path: str, ctx: Context):
        if value is None:
            return self.default_value(ctx)
        if not isinstance(value, Mapping):
            raise CaseError(path, f"expected a mapping, got {show(value)}")
        return copy.deepcopy(dict(value))

    def type_name(self) -> str:
        return "mapping"


Rule = Callable[[dict, str, Context], None]


class Section(Node):
    """A mapping with declared keys.

    ``rules`` run after the keys are resolved and may check combinations or
    fill derived values: ``rule(values, path, ctx)``. ``dims`` restricts a
    ``Union`` variant to 2D or 3D cases.
    """

    def __init__(self, fields: Mapping[str, Node], doc: str = "", rules: Sequence[Rule] = (),
                 dims: Sequence[int] | None = None):
        self.fields = dict(fields)
        self.doc = doc
        self.rules = tuple(rules)
        self.dims = tuple(dims) if dims is not None else None

    @property
    def default(self):
        # A section can be omitted when every key inside it has a default.
        if any(node.is_required for node in self.fields.values()):
            return REQUIRED
        return {}

    def default_value(self, ctx: Context, path: str = ""):
        return self.validate({}, path, ctx)

    def validate(self, value, path: str, ctx: Context, leading_keys: Sequence[str] = ()):
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise CaseError(path, f"expected {self.expected()}, got {show(value)}")
        self._reject_unknown_keys(value, path, leading_keys)
        resolved = {key: self._resolve_key(key, node, value, path, ctx)
                    for key, node in self.fields.items()}
        for rule in self.rules:
            rule(resolved, path, ctx)
        return resolved

    def _reject_unknown_keys(self, value: Mapping, path: str, leading_keys: Sequence[str]) -> None:
        allowed = [*leading_keys, *self.fields]
        for key in value:
            if key in self.fields or key in leading_keys:
                continue
            message = f"unknown key; allowed: {_listing(allowed)}"
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            if close:
                message += f"; did you mean {close[0]!r}?"
            raise CaseError(_join(path, str(key)), message)

    def _resolve_key(self, key: str, node: Node, value: Mapping, path: str, ctx: Context):
        child = _join(path, key)
        if key in value:
            return node.validate(value[key], child, ctx)
        if node.is_required:
            raise CaseError(child, f"required key missing; expected {node.expected()}")
        return node.default_value(ctx, child)

    def expected(self) -> str:
        required = [key for key, node in self.fields.items() if node.is_required]
        return f"a mapping with {_listing(required)}" if required else "a mapping"

    def type_name(self) -> str:
        return "section"

    def doc_rows(self, path: str) -> list[DocRow]:
        rows = [DocRow(path, "section", "", "", "", self.doc)] if path and self.doc else []
        for key, node in self.fields.items():
            rows.extend(node.doc_rows(_join(path, key)))
        return rows


def _as_node(item) -> Node:
    return item if isinstance(item, Node) else Param(item)


class ListOf(Node):
    """A list whose items all follow one declaration.

    ``unique='name'`` rejects two section items with the same value of that key.
    """

    def __init__(self, item, default=REQUIRED, min_items: int = 0, unique: str | None = None,
                 unit: str = "", doc: str = ""):
        self.item = _as_node(item)
        self.default = default
        self.min_items = min_items
        self.unique = unique
        self.unit = unit
        self.doc = doc

    def validate(self, value, path: str, ctx: Context):
        if value is None and self.default is None:
            return None
        if not isinstance(value, (list, tuple)):
            raise CaseError(path, f"expected {self.expected()}, got {show(value)}")
        if len(value) < self.min_items:
            raise CaseError(path, f"expected at least {self.min_items} item(s), got {len(value)}")
        items = [self.item.validate(item, _index(path, i), ctx) for i, item in enumerate(value)]
        if self.unique:
            self._reject_duplicates(items, path)
        return items

    def _reject_duplicates(self, items: list, path: str) -> None:
        first_seen: dict = {}
        for i, item in enumerate(items):
            key = item.get(self.unique)
            if key in first_seen:
                raise CaseError(_join(_index(path, i), self.unique),
                                f"duplicate {self.unique} {show(key)} (also used by {_index(path, first_seen[key])})")
            first_seen[key] = i

    def expected(self) -> str:
        return "a list"

    def type_name(self) -> str:
        if isinstance(self.item, (Section, Union)):
            return "list"
        return f"list of {self.item.type_name()}"

    def allowed_text(self) -> str:
        return self.item.allowed_text()

    def doc_rows(self, path: str) -> list[DocRow]:
        rows = super().doc_rows(path)
        if isinstance(self.item, (Section, Union)):
            rows.extend(self.item.doc_rows(f"{path}[]"))
        return rows


class Union(Node):
    """A mapping whose ``discriminator`` key picks the section for the rest."""

    def __init__(self, variants: Mapping[str, Section], discriminator: str = "type",
                 default=REQUIRED, doc: str = ""):
        self.variants = dict(variants)
        self.discriminator = discriminator
        self.default = default
        self.doc = doc

    def validate(self, value, path: str, ctx: Context):
        if value is None and self.default is None:
            return None
        if not isinstance(value, Mapping):
            raise CaseError(path, f"expected {self.expected()}, got {show(value)}")
        kind_path = _join(path, self.discriminator)
        kind = value.get(self.discriminator)
        if self.discriminator not in value:
            raise CaseError(kind_path, f"required key missing; allowed: {_listing(self.variants)}")
        if not isinstance(kind, str) or kind not in self.variants:
            raise CaseError(kind_path, f"{show(kind)} is not one of {_listing(self.variants)}")
        variant = self.variants[kind]
        if variant.dims is not None and ctx.dim is not None and ctx.dim not in variant.dims:
            only = " or ".join(f"{d}D" for d in variant.dims)
            raise CaseError(kind_path, f"{kind!r} is only available in {only} cases (dim is {ctx.dim})")
        rest = {k: v for k, v in value.items() if k != self.discriminator}
        resolved = variant.validate(rest, path, ctx, leading_keys=(self.discriminator,))
        return {self.discriminator: kind, **resolved}

    def expected(self) -> str:
        return f"a mapping with {self.discriminator}: {' | '.join(self.variants)}"

    def type_name(self) -> str:
        return f"one of {self.discriminator}"

    def doc_rows(self, path: str) -> list[DocRow]:
        rows = [DocRow(_join(path, self.discriminator), "string", self.default_text(), "",
                       _listing(self.variants), self.doc)]
        base = path.removesuffix("[]")
        for kind, variant in self.variants.items():
            only = f" ({' or '.join(f'{d}D' for d in variant.dims)} only)" if variant.dims else ""
            tagged = f"{base}[{self.discriminator}={kind}]"
            if variant.doc or only:
                rows.append(DocRow(tagged, "variant", "", "", "", (variant.doc + only).strip()))
            for key, node in variant.fields.items():
                rows.extend(node.doc_rows(f"{tagged}.{key}"))
        return rows


OneOf = Union


# --------------------------------------------------------------------------
# Reusable rules for Section(rules=...)
# --------------------------------------------------------------------------

def exactly_one_of(*keys: str) -> Rule:
    """Exactly one of ``keys`` must be set (not null)."""
    def rule(values: dict, path: str, ctx: Context) -> None:
        given = [key for key in keys if values.get(key) is not None]
        if not given:
            raise CaseError(path, f"give one of {_listing(keys)}")
        if len(given) > 1:
            raise CaseError(_join(path, given[1]), f"conflicts with {given[0]}; give only one of {_listing(keys)}")
    return rule


def at_most_one_of(*keys: str) -> Rule:
    """At most one of ``keys`` may be set (not null)."""
    def rule(values: dict, path: str, ctx: Context) -> None:
        given = [key for key in keys if values.get(key) is not None]
        if len(given) > 1:
            raise CaseError(_join(path, given[1]), f"conflicts with {given[0]}; give only one of {_listing(keys)}")
    return rule


def less_than(lo_key: str, hi_key: str) -> Rule:
    """``lo_key`` < ``hi_key``, componentwise for vectors; skipped when either is unset."""
    def rule(values: dict, path: str, ctx: Context) -> None:
        lo, hi = values.get(lo_key), values.get(hi_key)
        if lo is None or hi is None:
            return
        pairs = zip(lo, hi) if isinstance(lo, list) else [(lo, hi)]
        if not all(a < b for a, b in pairs):
            raise CaseError(_join(path, hi_key), f"{show(hi)} must be greater than {lo_key} {show(lo)}"
                            + (" in every component" if isinstance(lo, list) else ""))
    return rule


# --------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------

def validate(schema: Node, data) -> dict:
    """Check ``data`` against ``schema``; return a new dict with defaults filled.

    If the schema's top level declares ``dim``, it is resolved first so that
    ``Vector('dim')`` and dimension-restricted variants can use it.
    """
    ctx = Context()
    if isinstance(schema, Section) and "dim" in schema.fields and isinstance(data, Mapping):
        dim_node = schema.fields["dim"]
        if "dim" in data:
            ctx.dim = dim_node.validate(data["dim"], "dim", ctx)
        elif not dim_node.is_required:
            ctx.dim = dim_node.default_value(ctx)
    if isinstance(schema, Section) and not isinstance(data, Mapping) and data is not None:
        raise CaseError("", f"expected {schema.expected()} at the top level, got {show(data)}")
    return schema.validate(data, "", ctx)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def schema_docs(schema: Node) -> str:
    """Markdown reference table generated from the declarations."""
    lines = ["| key | type | default | unit | allowed | description |",
             "|---|---|---|---|---|---|"]
    for row in schema.doc_rows(""):
        cells = [f"`{row.path}`", row.type, f"`{row.default}`" if row.default else "",
                 row.unit, row.allowed, row.doc]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# YAML loading with friendlier numbers and duplicate-key detection
# --------------------------------------------------------------------------

class _CaseLoader(yaml.SafeLoader):
    """SafeLoader that reads ``1e5`` as a number and rejects duplicate keys."""


# YAML 1.1 only reads 1e5 / 1.0e5 as strings; users mean numbers.
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping_without_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict:
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # keys from a '<<' merge may be overridden on purpose
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=True)


_CaseLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                            _construct_mapping_without_duplicates)


def load_yaml(text: str, source: str | None = None):
    """Parse YAML text; syntax errors become a one-line ``CaseError``."""
    try:
        return yaml.load(text, Loader=_CaseLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or exc.context or "syntax error"
        raise CaseError("", f"invalid YAML{where}: {problem}", source) from None
    except yaml.YAMLError as exc:
        raise CaseError("", f"invalid YAML: {exc}", source) from None


# --------------------------------------------------------------------------
# Key paths and overrides
# --------------------------------------------------------------------------

_PART = re.compile(r"^([^\[\]=]+)((?:\[\d+\])*)$|^((?:\[\d+\])+)$")


def parse_key_path(path: str) -> list[str | int]:
    """Split ``materials[0].friction`` (or ``materials.0.friction``) into keys.

    Bracketed indices become ints; a bare number between dots stays a string
    and is treated as an index only when it meets a list.
    """
    if not path or path.startswith(".") or path.endswith(".") or ".." in path:
        raise CaseError(path, "malformed key path; expected e.g. run.steps or materials[0].friction")
    tokens: list[str | int] = []
    for part in path.split("."):
        match = _PART.match(part)
        if not match:
            raise CaseError(path, "malformed key path; expected e.g. run.steps or materials[0].friction")
        name, brackets = (match.group(1), match.group(2)) if match.group(1) else (None, match.group(3))
        if name is not None:
            tokens.append(name.strip())
        tokens.extend(int(i) for i in re.findall(r"\[(\d+)\]", brackets or ""))
    return tokens


def format_key_path(tokens: Sequence[str | int]) -> str:
    """Inverse of ``parse_key_path`` in bracket form, for error messages."""
    text = ""
    for token in tokens:
        text = _index(text, token) if isinstance(token, int) else _join(text, token)
    return text


def parse_value(text: str):
    """Parse an override value as YAML (``1e5`` -> float, ``[1,2]`` -> list)."""
    if text.strip() == "":
        return None
    return load_yaml(text)


def parse_override(assignment: str) -> tuple[str, object]:
    """Split ``key.path=value`` into the path and the parsed value."""
    path, sep, text = assignment.partition("=")
    if not sep or not path.strip():
        raise CaseError("--set", f"expected key.path=value, got {assignment!r}")
    try:
        value = parse_value(text)
    except CaseError as exc:
        raise CaseError(path.strip(), f"cannot parse value {text!r} ({exc.message})") from None
    return path.strip(), value


def _step_into(container, token, walked: list, origin: str):
    """Resolve one path token in ``container``; returns (container, key)."""
    if isinstance(container, list):
        if isinstance(token, str) and token.isdigit():
            token = int(token)
        if not isinstance(token, int):
            raise CaseError(format_key_path(walked), f"is a list; use an index like [0] ({origin})")
        if token >= len(container):
            raise CaseError(format_key_path([*walked, token]),
                            f"index out of range; the list has {len(container)} item(s) ({origin})")
        return container, token
    if isinstance(container, dict):
        if isinstance(token, int):
            raise CaseError(format_key_path(walked), f"is a mapping, not a list; use a key name ({origin})")
        return container, token
    raise CaseError(format_key_path(walked), f"is {show(container)}, not a mapping or list ({origin})")


def _walk_to_parent(data: dict, tokens: list, origin: str):
    """Follow all but the last token, creating empty sections on the way."""
    container, walked = data, []
    for token, next_token in zip(tokens[:-1], tokens[1:]):
        container, key = _step_into(container, token, walked, origin)
        walked.append(key)
        if isinstance(container, dict) and container.get(key) is None:
            if isinstance(next_token, int):
                raise CaseError(format_key_path(walked), f"no such list ({origin})")
            container[key] = {}
        container = container[key]
    container, key = _step_into(container, tokens[-1], walked, origin)
    return container, key


def set_by_path(data: dict, path: str, value, origin: str = "--set") -> dict:
    """Set ``data[path] = value`` in place; missing sections are created.

    The schema is not consulted here: a misspelt key is reported by
    ``validate`` with the usual "unknown key" message.
    """
    tokens = parse_key_path(path)
    container, key = _walk_to_parent(data, tokens, origin)
    container[key] = value
    return data


def apply_overrides(data: Mapping, overrides: Iterable[str]) -> dict:
    """Copy of ``data`` with each ``key.path=value`` assignment applied in order."""
    result = copy.deepcopy(dict(data))
    for assignment in overrides:
        path, value = parse_override(assignment)
        set_by_path(result, path, value, origin=f"--set {assignment}")
    return result


def deep_merge(base: Mapping, overrides: Mapping, origin: str = "override") -> dict:
    """New dict: ``overrides`` merged into ``base``.

    Nested mappings merge key by key; anything else (lists included) is
    replaced. Override keys may be dotted paths such as ``run.steps`` or
    ``materials[0].friction``.
    """
    result = copy.deepcopy(dict(base))
    for raw_key, value in overrides.items():
        tokens = parse_key_path(str(raw_key))
        container, key = _walk_to_parent(result, tokens, f"{origin} {raw_key}")
        existing = container[key] if isinstance(container, list) else container.get(key)
        if isinstance(existing, Mapping) and isinstance(value, Mapping):
            container[key] = deep_merge(existing, value, origin)
        else:
            container[key] = copy.deepcopy(value)
    return result
