"""The runs filter language (`GET /api/runs?filter=`, the Runs page's filter box), run in SQL.

    method = constrained and params.alpha < 0.01 and metrics.eval/reward > 0.9 and tags.paper

Grammar (keywords in any case; `and` binds tighter than `or`; parentheses group):

    expr       := term ("or" term)*
    term       := factor ("and" factor)*
    factor     := "not" factor | "(" expr ")" | comparison | presence
    comparison := field op value          op: = == != < <= > >= ~ (contains) !~
    presence   := tags.NAME | params.KEY | metrics.KEY      (the run has it)
    field      := id | name | status | task | method | seed | notes | experiment
                | created_at | started_at | ended_at | params.KEY | metrics.KEY
    value      := number | 'text' | "text" | bare-word

`params.KEY` compares the run's flattened config (numbers as numbers, so `params.lr = 1e-3`
matches a logged 0.001); `metrics.KEY` compares the latest value of that metric. A key holds
letters, digits and `_ . / : -`; quote any other (`params."my key"`). `param.`, `metric.` and
`tag.` (the URL filters' spelling) are accepted too. Errors name the offending token and its
column, e.g. "expected a value after '<' at column 14".
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import ColumnElement, String, and_, exists, false, func, not_, or_, select
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.ext.compiler import compiles
from sqlalchemy.sql.expression import cast
from sqlalchemy.sql.functions import FunctionElement

from storage import models
from storage.errors import StorageError
from storage.params import param_number, param_text
from storage.utc import as_utc

MAX_FILTER_CHARS = 2000
MAX_DEPTH = 32  # nesting of parentheses and `not`: a deeper one is refused, not a RecursionError

TEXT_COLUMNS = ("name", "status", "task", "method", "notes")
NUMBER_COLUMNS = ("id", "seed")
TIME_COLUMNS = ("created_at", "started_at", "ended_at")
FIELDS = (*NUMBER_COLUMNS, *TEXT_COLUMNS, "experiment", *TIME_COLUMNS)
PREFIXES = {"params": "params", "param": "params", "metrics": "metrics", "metric": "metrics",
            "tags": "tags", "tag": "tags"}  # fmt: skip
ORDERING = ("<", "<=", ">", ">=")
OPERATORS = ("=", "==", "!=", *ORDERING, "~", "!~")
KEYWORDS = ("and", "or", "not")


class InvalidFilter(StorageError):
    """A filter that does not parse or cannot be run (HTTP 422 naming the `filter` field)."""

    def __init__(self, message: str, column: int | None = None):
        where = f" at column {column}" if column is not None else ""
        super().__init__(f"{message}{where}")
        self.column = column


# ---- tokens --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Token:
    kind: str  # word | string | op | lparen | rparen | end
    text: str
    column: int  # 1-based, what the error message shows

    def shown(self) -> str:
        return "the end of the filter" if self.kind == "end" else repr(self.text)


_TOKEN = re.compile(
    r"""(?P<space>\s+)
      | (?P<string>"(?:[^"\\]|\\.)*"|'(?:[^'\\]|\\.)*')
      | (?P<op><=|>=|!=|==|!~|=|<|>|~)
      | (?P<lparen>\()
      | (?P<rparen>\))
      | (?P<word>[\w.:/+\-]+)""",  # \w: letters of any script (a name ~ über needs no quotes)
    re.VERBOSE,
)


def tokenize(text: str) -> list[Token]:
    out, pos = [], 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            if text[pos] in "\"'":
                raise InvalidFilter(f"unterminated quote {text[pos]}", pos + 1)
            raise InvalidFilter(f"unexpected character {text[pos]!r}", pos + 1)
        kind = m.lastgroup
        assert kind is not None
        if kind == "string":
            body = m.group()[1:-1]
            out.append(Token("string", re.sub(r"\\(.)", r"\1", body), pos + 1))
        elif kind != "space":
            out.append(Token(kind, m.group(), pos + 1))
        pos = m.end()
    out.append(Token("end", "", len(text) + 1))
    return out


# ---- syntax tree ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Field:
    kind: str  # column | params | metrics | tags
    name: str
    column: int


@dataclass(frozen=True)
class Compare:
    field: Field
    op: str
    value: str
    quoted: bool  # a quoted value is always text, `'1'` included
    column: int  # the operator's: errors about what it cannot compare point there
    value_column: int  # errors about the value itself (not a number, not a date) point here


@dataclass(frozen=True)
class Has:
    field: Field


@dataclass(frozen=True)
class Not:
    inner: Node


@dataclass(frozen=True)
class Both:
    op: str  # and | or
    parts: tuple[Node, ...]


Node = Compare | Has | Not | Both


class _Parser:
    def __init__(self, text: str):
        self.tokens = tokenize(text)
        self.i = 0
        self.depth = 0

    def peek(self) -> Token:
        return self.tokens[self.i]

    def take(self) -> Token:
        t = self.tokens[self.i]
        self.i += 1
        return t

    def keyword(self, word: str) -> bool:
        t = self.peek()
        if t.kind == "word" and t.text.lower() == word:
            self.i += 1
            return True
        return False

    def parse(self) -> Node:
        node = self.expr()
        t = self.peek()
        if t.kind != "end":
            hint = " (join conditions with 'and' or 'or')" if t.kind in ("word", "string") else ""
            raise InvalidFilter(f"unexpected {t.shown()}{hint}", t.column)
        return node

    def expr(self) -> Node:
        parts = [self.term()]
        while self.keyword("or"):
            parts.append(self.term())
        return parts[0] if len(parts) == 1 else Both("or", tuple(parts))

    def term(self) -> Node:
        parts = [self.factor()]
        while self.keyword("and"):
            parts.append(self.factor())
        return parts[0] if len(parts) == 1 else Both("and", tuple(parts))

    def factor(self) -> Node:
        t = self.peek()
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise InvalidFilter(f"nested deeper than {MAX_DEPTH} levels", t.column)
        try:
            if self.keyword("not"):
                return Not(self.factor())
            if t.kind == "lparen":
                self.take()
                node = self.expr()
                close = self.take()
                if close.kind != "rparen":
                    raise InvalidFilter(f"expected ')' but found {close.shown()}", close.column)
                return node
            field = self.field()
            op = self.peek()
            if op.kind != "op":
                if field.kind == "column":
                    raise InvalidFilter(
                        f"expected an operator ({' '.join(OPERATORS)}) after {field.name!r}, "
                        f"found {op.shown()}",
                        op.column,
                    )
                return Has(field)
            self.take()
            value = self.take()
            if value.kind not in ("word", "string"):
                raise InvalidFilter(f"expected a value after {op.text!r}", value.column)
            if value.kind == "word" and value.text.lower() in KEYWORDS:
                raise InvalidFilter(f"expected a value after {op.text!r}, found {value.shown()}",
                                    value.column)  # fmt: skip
            return Compare(
                field, op.text, value.text, value.kind == "string", op.column, value.column
            )
        finally:
            self.depth -= 1

    def field(self) -> Field:
        t = self.take()
        if t.kind != "word" or t.text.lower() in KEYWORDS:
            raise InvalidFilter(f"expected a field, found {t.shown()}", t.column)
        head, dot, key = t.text.partition(".")
        if dot and head.lower() in PREFIXES:
            kind = PREFIXES[head.lower()]
            if (
                not key
                and self.peek().kind == "string"
                and self.peek().column == t.column + len(t.text)
            ):
                key = self.take().text  # params."a key with spaces"
            if not key:
                raise InvalidFilter(f"{head}. needs a key, e.g. {head}.alpha", t.column)
            return Field(kind, key, t.column)
        if t.text.lower() in FIELDS:
            return Field("column", t.text.lower(), t.column)
        raise InvalidFilter(
            f"unknown field {t.text!r}; one of {', '.join(FIELDS)}, params.KEY, metrics.KEY, "
            "tags.NAME",
            t.column,
        )


def parse(text: str) -> Node:
    """The syntax tree of a filter; InvalidFilter (naming the token and column) if it has none."""
    if len(text) > MAX_FILTER_CHARS:
        raise InvalidFilter(f"longer than {MAX_FILTER_CHARS} characters")
    if not text.strip():
        raise InvalidFilter("empty filter")
    return _Parser(text).parse()


# ---- SQL -----------------------------------------------------------------------------------------


def _number(c: Compare) -> float | None:
    return None if c.quoted else param_number(c.value)


def _need_number(c: Compare, what: str) -> float:
    n = _number(c)
    if n is None:
        raise InvalidFilter(f"{what} {c.op} needs a number, not {c.value!r}", c.value_column)
    return n


def _ordered(col: Any, op: str, v: Any) -> ColumnElement[bool]:
    return {
        "=": col == v, "==": col == v, "!=": col != v,
        "<": col < v, "<=": col <= v, ">": col > v, ">=": col >= v,
    }[op]  # fmt: skip


class unicode_lower(FunctionElement):  # the SQL function's name
    """lower() that folds every letter: SQLite's own folds ASCII only, so there it is the
    Python function storage/db.py registers on each connection; PostgreSQL's lower() does."""

    type = String()
    inherit_cache = True


@compiles(unicode_lower)
def _lower_default(element: Any, compiler: Any, **kw: Any) -> str:
    return f"lower({compiler.process(element.clauses, **kw)})"


@compiles(unicode_lower, "sqlite")
def _lower_sqlite(element: Any, compiler: Any, **kw: Any) -> str:
    return f"unicode_lower({compiler.process(element.clauses, **kw)})"


def _contains(col: Any, text: str) -> ColumnElement[bool]:
    escaped = text.lower().replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return unicode_lower(col).like(f"%{escaped}%", escape="\\")


def _time(c: Compare) -> datetime:
    try:
        t = datetime.fromisoformat(c.value)
    except ValueError:
        raise InvalidFilter(
            f"{c.field.name} needs a date or time like 2026-12-01 or 2026-12-01T09:30, "
            f"not {c.value!r}",
            c.value_column,
        ) from None
    # in UTC: SQLite stores the wall clock of the value as given, dropping its offset
    return as_utc(t)


def _column(c: Compare) -> ColumnElement[bool]:
    R, name = models.Run, c.field.name
    if name in NUMBER_COLUMNS:
        if c.op in ("~", "!~"):
            raise InvalidFilter(f"{name} is a number: {c.op} compares text", c.column)
        v = _need_number(c, name)
        if abs(v) >= 2**63:
            raise InvalidFilter(f"{name} {c.op} needs a number below 2^63", c.value_column)
        return _ordered(getattr(R, name), c.op, int(v) if v.is_integer() else v)
    if name in TIME_COLUMNS:
        if c.op in ("~", "!~"):
            raise InvalidFilter(f"{name} is a time: {c.op} compares text", c.column)
        return _ordered(getattr(R, name), c.op, _time(c))
    col = (
        select(models.Experiment.name)
        .where(models.Experiment.id == R.experiment_id)
        .scalar_subquery()
        if name == "experiment"
        else getattr(R, name)
    )
    if c.op in ORDERING:
        raise InvalidFilter(f"{name} is text: use = != ~ (contains) or !~", c.column)
    if c.op == "~":
        return _contains(col, c.value)
    if c.op == "!~":
        return or_(col.is_(None), not_(_contains(col, c.value)))
    return col == c.value if c.op in ("=", "==") else or_(col.is_(None), col != c.value)


def _param(c: Compare) -> ColumnElement[bool]:
    P = models.Param
    n = _number(c)
    if c.op in ORDERING:
        cond = _ordered(P.num, c.op, _need_number(c, f"params.{c.field.name}"))
    elif c.op in ("~", "!~"):
        cond = _contains(P.value, c.value)
    else:  # a number matches whatever spelling the run logged (1e-3 = 0.001); text matches text
        col, v = (P.num, n) if n is not None else (P.value, param_text(c.value))
        cond = col == v if c.op in ("=", "==") else or_(col.is_(None), col != v)
    negate = c.op == "!~"
    found = exists().where(P.run_id == models.Run.id, P.key == c.field.name,
                           not_(cond) if negate else cond)  # fmt: skip
    return found


def _metric(c: Compare) -> ColumnElement[bool]:
    L = models.LatestMetric
    if c.op in ("~", "!~"):
        raise InvalidFilter(f"metrics.{c.field.name} is a number: {c.op} compares text", c.column)
    v = _need_number(c, f"metrics.{c.field.name}")
    return exists().where(L.run_id == models.Run.id, L.key == c.field.name,
                          _ordered(L.value, c.op, v))  # fmt: skip


def has_tag(tag: str, dialect: str) -> ColumnElement[bool]:
    """The run's tags list holds `tag` (JSON containment is spelt differently per database)."""
    R = models.Run
    if dialect == "postgresql":
        return cast(R.tags, JSONB).contains([tag])
    each = func.json_each(R.tags).table_valued("value")
    return exists().select_from(each).where(each.c.value == tag)


def _has(f: Field, dialect: str) -> ColumnElement[bool]:
    if f.kind == "tags":
        return has_tag(f.name, dialect)
    if f.kind == "params":
        P = models.Param
        return exists().where(P.run_id == models.Run.id, P.key == f.name)
    L = models.LatestMetric
    return exists().where(L.run_id == models.Run.id, L.key == f.name)


def to_sql(node: Node, dialect: str) -> ColumnElement[bool]:
    """The WHERE clause over `runs` of a parsed filter (InvalidFilter where a value does not fit)."""
    if isinstance(node, Both):
        parts = [to_sql(p, dialect) for p in node.parts]
        return and_(*parts) if node.op == "and" else or_(*parts)
    if isinstance(node, Not):
        # two-valued: `not task = x` keeps the runs without a task (SQL's NOT NULL is NULL)
        return not_(func.coalesce(to_sql(node.inner, dialect), false()))
    if isinstance(node, Has):
        return _has(node.field, dialect)
    kind = node.field.kind
    if kind == "column":
        return _column(node)
    if kind == "params":
        return _param(node)
    if kind == "metrics":
        return _metric(node)
    # tags.paper = true is the same as tags.paper; other comparisons on a tag mean nothing
    if node.op in ("=", "==") and node.value.lower() in ("true", "1"):
        return has_tag(node.field.name, dialect)
    if node.op in ("=", "==") and node.value.lower() in ("false", "0"):
        return not_(has_tag(node.field.name, dialect))
    raise InvalidFilter(f"tags.{node.field.name} is there or not: write tags.{node.field.name} "
                        f"or not tags.{node.field.name}", node.column)  # fmt: skip


def where(text: str, dialect: str) -> ColumnElement[bool]:
    """Parse and compile in one go (the store's entry point)."""
    return to_sql(parse(text), dialect)


def check(text: str) -> None:
    """Raise InvalidFilter for every filter the store would refuse (the API's early 422)."""
    to_sql(parse(text), "sqlite")  # no error depends on the database
