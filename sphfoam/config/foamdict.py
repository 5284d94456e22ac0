"""A small, hand-written parser for OpenFOAM-style dictionary files.

Supported subset
----------------
* ``//`` line comments and ``/* ... */`` block comments.
* ``key value;`` entries. Keys are bare words (``endTime``, ``div(phi,U)``,
  ``a.b:c-d``), numbers or quoted strings. The ``FoamFile { ... }`` header is
  kept as an ordinary sub-dictionary under the key ``"FoamFile"``.
* Values: ``int`` (``10``), ``float`` (``1e-6``, ``-9.81``), words (``yes``,
  ``latestTime``, ``CISPH-HS-ASA``; *not* converted to bool), quoted strings
  (quotes removed, ``\\"`` unescaped), lists ``( ... )`` (nested, may contain
  ``{ ... }`` sub-dictionaries), count-prefixed lists ``3(1 2 3)`` and uniform
  lists ``3{0}``, and dimension sets ``[0 2 -1 0 0 0 0]`` or ``[m^2 s^-1]``
  (``[m^2/s]``; a ``/`` divides by the one factor after it) -> :class:`Dimensions`.
* Several value tokens before ``;`` (``nu [0 2 -1 0 0 0 0] 1e-06;``) give a
  Python list of those values.
* Sub-dictionaries ``name { ... }`` (a stray ``;`` after ``}`` is tolerated).
* Macros, expanded in a second pass (so forward references work): ``$var``
  searches the current scope and then the enclosing ones; ``$a.b`` reaches into
  sub-dictionaries; ``$:a.b`` starts at the top level; ``${var}`` is accepted
  too. A macro used as a value is replaced by (a copy of) the referenced value;
  a macro standing as an entry (``$defaults;``) merges that dictionary's keys.
* ``#include "file"`` and ``#includeIfPresent "file"`` (relative to the
  including file's folder); a ``FoamFile`` header inside an included file is
  dropped.
* Duplicate keys: the later one wins, sub-dictionaries are merged recursively.
  The result preserves insertion order.

Not supported (a :class:`FoamSyntaxError` names the directive): ``#includeEtc``,
``#includeFunc``, ``#inputMode``, ``#remove``, ``#calc``, ``#codeStream``, code
blocks ``#{ ... #}`` and any other ``#`` directive. Also unsupported: scaled
units in dimension sets (``[g]``, ``[mm]``, ``[bar]``: only kg m s K mol A cd N
Pa J W), macros inside quoted strings, ``$..parent`` scoping, regex key
matching, and environment variables in include paths.
"""

from __future__ import annotations

import copy
import os
import pathlib
import re
from dataclasses import dataclass, field

__all__ = ["Dimensions", "FoamSyntaxError", "parse_file", "parse_string"]


class FoamSyntaxError(ValueError):
    """A syntax or macro error, located as ``filename:line:col: msg``."""

    def __init__(self, msg: str, filename: str = "<string>", line: int = 0, col: int = 0):
        self.msg, self.filename, self.line, self.col = msg, filename, line, col
        super().__init__(f"{filename}:{line}:{col}: {msg}")

    def __reduce__(self):
        return (type(self), (self.msg, self.filename, self.line, self.col))


class Dimensions(tuple):
    """A dimension set such as ``[0 2 -1 0 0 0 0]`` (mass length time ...)."""

    def __repr__(self) -> str:
        return f"Dimensions({list(self)!r})"

    def __str__(self) -> str:
        return "[" + " ".join(str(x) for x in self) + "]"


# --------------------------------------------------------------------------- tokens
_NUM_RE = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_INT_RE = re.compile(r"[-+]?\d+")
_MACRO_RE = re.compile(r"\$(?:\{([^}\s]*)\}|([\w.:\-]*))")
_DIRECTIVE_RE = re.compile(r"#(?:\{|\}|[A-Za-z_]\w*)?")
_WORD_STOP = frozenset(' \t\r\n\f\v{};[]"')
_PUNCT = frozenset("{}()[];")
# OpenFOAM's order: mass length time temperature moles current luminous intensity
_UNITS = {"kg": (1, 0, 0, 0, 0, 0, 0), "m": (0, 1, 0, 0, 0, 0, 0), "s": (0, 0, 1, 0, 0, 0, 0),
          "K": (0, 0, 0, 1, 0, 0, 0), "mol": (0, 0, 0, 0, 1, 0, 0), "A": (0, 0, 0, 0, 0, 1, 0),
          "cd": (0, 0, 0, 0, 0, 0, 1), "N": (1, 1, -2, 0, 0, 0, 0), "Pa": (1, -1, -2, 0, 0, 0, 0),
          "J": (1, 2, -2, 0, 0, 0, 0), "W": (1, 2, -3, 0, 0, 0, 0)}
_UNIT_FACTOR_RE = re.compile(r"(/?)([A-Za-z]+)(?:\^([-+]?\d+))?")
_UNIT_PRODUCT_RE = re.compile(r"(?:1(?=/))?(?:/?[A-Za-z]+(?:\^[-+]?\d+)?)+")   # kg/m^3, 1/s
_UNSUPPORTED_HINT = "is not supported by sphfoam"


@dataclass
class _Tok:
    kind: str  # one of _PUNCT, "word", "num", "str", "macro", "directive", "eof"
    text: str
    value: object
    line: int
    col: int
    end_line: int
    end_col: int


def _tokenize(text: str, filename: str) -> list[_Tok]:
    toks: list[_Tok] = []
    i, n, line, ls = 0, len(text), 1, 0  # ls: index where the current line starts

    def add(kind, j, value=None):
        nonlocal i, line, ls
        sline, scol = line, i - ls + 1
        nl = text.count("\n", i, j)
        if nl:
            line += nl
            ls = text.rfind("\n", i, j) + 1
        toks.append(_Tok(kind, text[i:j], value, sline, scol, line, j - ls + 1))
        i = j

    while i < n:
        c = text[i]
        if c == "\n":
            i += 1
            line, ls = line + 1, i
        elif c.isspace():
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j < 0:
                raise FoamSyntaxError("unterminated block comment '/*'", filename, line, i - ls + 1)
            add("comment", j + 2)
            toks.pop()
        elif c in _PUNCT:
            add(c, i + 1)
        elif c == '"':
            j, buf = i + 1, []
            while j < n and text[j] != '"':
                if text[j] == "\\" and j + 1 < n and text[j + 1] in '"\\':
                    j += 1
                buf.append(text[j])
                j += 1
            if j >= n:
                raise FoamSyntaxError("unterminated string", filename, line, i - ls + 1)
            add("str", j + 1, "".join(buf))
        elif c == "$":
            m = _MACRO_RE.match(text, i)
            name = m.group(1) if m.group(1) is not None else m.group(2)
            if not name:
                raise FoamSyntaxError("'$' must be followed by a macro name", filename, line, i - ls + 1)
            add("macro", m.end(), name)
        elif c == "#":
            m = _DIRECTIVE_RE.match(text, i)
            add("directive", m.end(), m.group(0))
        else:
            j, depth = i, 0
            while j < n:
                ch = text[j]
                if ch in _WORD_STOP or (ch == "/" and text[j + 1:j + 2] in ("/", "*")):
                    break
                if ch == "(":
                    if _NUM_RE.fullmatch(text, i, j):  # count prefix: 3(1 2 3)
                        break
                    depth += 1
                elif ch == ")":
                    if depth == 0:
                        break
                    depth -= 1
                j += 1
            word = text[i:j]
            if _INT_RE.fullmatch(word):
                add("num", j, int(word))
            elif _NUM_RE.fullmatch(word):
                add("num", j, float(word))
            else:
                add("word", j, word)
    toks.append(_Tok("eof", "", None, line, i - ls + 1, line, i - ls + 1))
    return toks


def _describe(tok: _Tok) -> str:
    return "end of file" if tok.kind == "eof" else repr(tok.text)


# --------------------------------------------------------------------------- raw tree
@dataclass(eq=False)
class _Macro:
    name: str
    filename: str
    line: int
    col: int


@dataclass(eq=False)
class _Entry:
    key: str | None  # None: a ``$macro`` merge entry; value is then the _Macro
    value: object
    scope: "_RawDict"


@dataclass(eq=False)
class _RawDict:
    parent: "_RawDict | None"
    entries: list[_Entry] = field(default_factory=list)


class _Parser:
    _MAX_INCLUDE_DEPTH = 32

    def __init__(self, text: str, filename: str, include_dir: pathlib.Path | None, depth: int = 0):
        self.filename, self.include_dir, self.depth = filename, include_dir, depth
        self.toks, self.pos, self.prev = _tokenize(text, filename), 0, None

    def error(self, msg: str, tok_or_pos) -> FoamSyntaxError:
        if isinstance(tok_or_pos, _Tok):
            return FoamSyntaxError(msg, self.filename, tok_or_pos.line, tok_or_pos.col)
        return FoamSyntaxError(msg, self.filename, *tok_or_pos)

    def peek(self) -> _Tok:
        return self.toks[self.pos]

    def take(self) -> _Tok:
        tok = self.toks[self.pos]
        if tok.kind != "eof":
            self.pos += 1
        self.prev = tok
        return tok

    # ---------------------------------------------------------------- dictionaries
    def parse_body(self, raw: _RawDict, opener: _Tok | None, top_of_include: bool = False) -> None:
        """Parse entries into *raw* until the matching '}' (or EOF if no opener)."""
        n_before = len(raw.entries)
        while True:
            tok = self.peek()
            if tok.kind == "eof":
                if opener is not None:
                    raise self.error("unterminated dictionary: '{' has no matching '}'", opener)
                return
            if tok.kind == "}":
                if opener is None:
                    raise self.error("unexpected '}' (no dictionary is open)", tok)
                self.take()
                return
            self.take()
            if tok.kind == ";":
                continue
            if tok.kind == "directive":
                self.directive(tok, raw)
            elif tok.kind == "macro":
                raw.entries.append(_Entry(None, self.macro(tok), raw))
                if self.peek().kind == ";":
                    self.take()
            elif tok.kind in ("word", "str", "num"):
                key = tok.value if tok.kind == "str" else tok.text
                value = self.entry_value(key, tok, raw)
                if not (top_of_include and key == "FoamFile" and len(raw.entries) == n_before):
                    raw.entries.append(_Entry(key, value, raw))
            else:
                raise self.error(f"unexpected {_describe(tok)}, expected a keyword", tok)

    def entry_value(self, key: str, key_tok: _Tok, scope: _RawDict):
        first = self.peek()
        if first.kind == "{":
            self.take()
            sub = _RawDict(scope)
            self.parse_body(sub, first)
            return sub
        if first.kind in ("eof", "}", ";"):
            where = "unexpected end of file" if first.kind == "eof" else f"got {_describe(first)}"
            raise self.error(f"key '{key}' has no value ({where})", key_tok)
        items = []
        while True:
            tok = self.peek()
            if tok.kind == ";":
                self.take()
                break
            new_line = bool(items) and tok.line > self.prev.end_line
            if tok.kind in ("eof", "}", "{") or (new_line and tok.kind in ("word", "str", "macro")):
                raise self.error(f"expected ';' after value of key '{key}'",
                                 (self.prev.end_line, self.prev.end_col))
            if tok.kind in (")", "]"):
                raise self.error(f"unexpected {_describe(tok)} in value of key '{key}'", tok)
            items.append(self.item(scope))
        return items[0] if len(items) == 1 else items

    # ---------------------------------------------------------------- values
    def macro(self, tok: _Tok) -> _Macro:
        return _Macro(tok.value, self.filename, tok.line, tok.col)
    def item(self, scope: _RawDict):
        tok = self.take()
        kind = tok.kind
        if kind == "num":
            nxt = self.peek()
            adjacent = nxt.line == tok.end_line and nxt.col == tok.end_col
            count_like = adjacent or nxt.line > tok.end_line  # "3(" or "3\n(" as OpenFOAM writes
            if isinstance(tok.value, int) and tok.value >= 0 and nxt.kind == "(" and count_like:
                save = self.pos
                lst = self.item(scope)
                if len(lst) == tok.value:
                    return lst
                if adjacent:
                    raise self.error(f"list has {len(lst)} elements but its count prefix says {tok.value}", tok)
                self.pos = save  # "2 (1 2 3)": an int followed by a list
            elif isinstance(tok.value, int) and tok.value >= 0 and nxt.kind == "{" and adjacent:
                self.take()
                val = self.item(scope)
                if self.take().kind != "}":
                    raise self.error("expected '}' to close uniform list 'N{value}'", self.prev)
                return [val] * tok.value
            return tok.value
        if kind in ("word", "str", "macro"):
            return self.macro(tok) if kind == "macro" else tok.value
        if kind == "(":
            out = []
            while True:
                nxt = self.peek()
                if nxt.kind == ")":
                    self.take()
                    return out
                if nxt.kind == "eof":
                    raise self.error("unterminated list: '(' has no matching ')'", tok)
                if nxt.kind == "{":
                    self.take()
                    sub = _RawDict(scope)
                    self.parse_body(sub, nxt)
                    out.append(sub)
                elif nxt.kind in ("}", "]", ";"):
                    raise self.error(
                        f"unexpected {_describe(nxt)}: expected ')' to close the list opened at "
                        f"{tok.line}:{tok.col}", nxt)
                else:
                    out.append(self.item(scope))
        if kind == "[":
            dims, units = [], []
            while True:
                nxt = self.take()
                if nxt.kind == "]":
                    break
                if nxt.kind == "eof":
                    raise self.error("unterminated dimension set: '[' has no matching ']'", tok)
                if nxt.kind == "num" and not units:
                    dims.append(nxt.value)
                elif nxt.kind == "word" and not dims:
                    units.append(nxt)
                else:
                    raise self.error(f"expected {'a unit' if units else 'a number'} in dimension set, got "
                                     f"{_describe(nxt)} (write the exponents, [0 2 -1 0 0 0 0], or the units, "
                                     f"[m^2 s^-1])", nxt)
            if units:
                return self.symbolic_dimensions(units)
            if len(dims) not in (5, 7):
                raise self.error(f"a dimension set needs 5 or 7 exponents, got {len(dims)}", tok)
            return Dimensions(dims)
        if kind == "directive":
            raise self.error(f"directive '{tok.text}' {_UNSUPPORTED_HINT} (in a value)", tok)
        raise self.error(f"unexpected {_describe(tok)}", tok)

    def symbolic_dimensions(self, words: list) -> "Dimensions":
        """``[kg m^-3]``, ``[m^2/s]``, ``[1/s]``: the units' exponents,
        multiplied out (a ``/`` divides by the one factor after it)."""
        total = [0] * 7
        for w in words:
            if not _UNIT_PRODUCT_RE.fullmatch(w.text):
                raise self.error(f"'{w.text}' is not a unit product (write kg, m^-3, m^2/s ...)", w)
            for divide, unit, power in _UNIT_FACTOR_RE.findall(w.text):
                if unit not in _UNITS:
                    raise self.error(f"unknown unit '{unit}' in dimension set; known units: "
                                     f"{' '.join(_UNITS)}", w)
                n = int(power) if power else 1
                for k, e in enumerate(_UNITS[unit]):
                    total[k] += -n * e if divide else n * e
        return Dimensions(total)

    # ---------------------------------------------------------------- directives
    def directive(self, tok: _Tok, raw: _RawDict) -> None:
        name = tok.text
        if name not in ("#include", "#includeIfPresent"):
            raise self.error(f"directive '{name}' {_UNSUPPORTED_HINT}", tok)
        arg = self.take()
        if arg.kind not in ("str", "word"):
            raise self.error(f"'{name}' expects a file name, got {_describe(arg)}", arg)
        base = self.include_dir if self.include_dir is not None else pathlib.Path.cwd()
        path = base / str(arg.value)
        if self.depth >= self._MAX_INCLUDE_DEPTH:
            raise self.error(f"'{name}' nested too deeply (recursive include of '{arg.value}'?)", tok)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            if name == "#includeIfPresent":
                return
            raise self.error(f"cannot read included file '{path}': {exc.strerror or exc}", arg) from None
        sub = _Parser(text, str(path), path.parent, self.depth + 1)
        sub.parse_body(raw, None, top_of_include=True)


# --------------------------------------------------------------------------- expansion
_MISSING = object()


def _assign(out: dict, key, value) -> None:
    """Set *key*; a dict over a dict merges recursively (into a fresh copy)."""
    old = out.get(key, _MISSING)
    if isinstance(old, dict) and isinstance(value, dict):
        value = _merged(old, value)
    out[key] = value


def _merged(a: dict, b: dict) -> dict:
    new = dict(a)
    for k, v in b.items():
        _assign(new, k, v)
    return new


class _Resolver:
    def __init__(self, root: _RawDict):
        self.root = root
        self.cache: dict[int, object] = {}
        self.active: set[int] = set()
        self.stack: list[_Macro] = []  # macros being expanded, for error locations

    def build(self, raw: _RawDict) -> dict:
        out: dict = {}
        for e in raw.entries:
            if e.key is None:
                for k, v in copy.deepcopy(self.entry_value(e)).items():
                    _assign(out, k, v)
            else:
                _assign(out, e.key, self.entry_value(e))
        return out

    def entry_value(self, e: _Entry):
        k = id(e)
        if k in self.cache:
            return self.cache[k]
        if k in self.active:
            m = self.stack[-1]
            raise FoamSyntaxError(f"circular macro reference: '${m.name}' depends on itself",
                                  m.filename, m.line, m.col)
        self.active.add(k)
        try:
            if e.key is None:
                v = self.expand(e.value, e.scope)
                if not isinstance(v, dict):
                    m = e.value
                    raise FoamSyntaxError(f"macro '${m.name}' used as an entry must refer to a "
                                          f"dictionary", m.filename, m.line, m.col)
            else:
                v = self.value(e.value, e.scope)
        finally:
            self.active.discard(k)
        self.cache[k] = v
        return v

    def value(self, v, scope: _RawDict):
        if isinstance(v, _Macro):
            return copy.deepcopy(self.expand(v, scope))
        if isinstance(v, _RawDict):
            return self.build(v)
        if isinstance(v, list):
            return [self.value(x, scope) for x in v]
        return v

    def expand(self, m: _Macro, scope: _RawDict):
        self.stack.append(m)
        try:
            return self._expand(m, scope)
        finally:
            self.stack.pop()

    def _expand(self, m: _Macro, scope: _RawDict):
        name = m.name
        if name.startswith(":"):
            scopes, attempts = [self.root], [name[1:].split(".")]
        else:
            scopes = []
            s = scope
            while s is not None:
                scopes.append(s)
                s = s.parent
            attempts = [[name]] + ([name.split(".")] if "." in name else [])
        for parts in attempts:
            for s in scopes:
                r = self.lookup(s, parts)
                if r is not _MISSING:
                    return r
        raise FoamSyntaxError(f"undefined macro '${name}'", m.filename, m.line, m.col)

    def candidates(self, raw: _RawDict, key: str) -> list:
        """Definitions of *key* in *raw*, in order: ('entry', e) or ('value', v)."""
        out = []
        for e in raw.entries:
            if e.key == key:
                out.append(("entry", e))
            elif e.key is None and id(e) not in self.active:
                merged = self.entry_value(e)
                if key in merged:
                    out.append(("value", merged[key]))
        return out

    def lookup(self, container, parts: list[str]):
        key, rest = parts[0], parts[1:]
        if not key:
            return _MISSING
        if isinstance(container, dict):
            v = container.get(key, _MISSING)
            if v is _MISSING or not rest:
                return v
            return self.lookup(v, rest) if isinstance(v, dict) else _MISSING
        if not isinstance(container, _RawDict):
            return _MISSING
        cands = self.candidates(container, key)
        resolve = lambda c: c[1] if c[0] == "value" else self.entry_value(c[1])  # noqa: E731
        if not rest:
            if not cands:
                return _MISSING
            vals = []  # the last definition, merged over earlier dicts
            for c in reversed(cands):
                vals.append(resolve(c))
                if not isinstance(vals[-1], dict):
                    break
            result = vals.pop()
            while vals:
                result = _merged(result, vals.pop())
            return result
        for c in reversed(cands):
            if c[0] == "entry" and isinstance(c[1].value, _RawDict):
                r = self.lookup(c[1].value, rest)
            else:
                r = self.lookup(resolve(c), rest)
            if r is not _MISSING:
                return r
        return _MISSING


# --------------------------------------------------------------------------- API
def parse_string(text: str, filename: str = "<string>",
                 include_dir: pathlib.Path | None = None) -> dict:
    """Parse dictionary *text*; ``#include`` paths are relative to *include_dir*
    (the current directory when None)."""
    inc = pathlib.Path(include_dir) if include_dir is not None else None
    root = _RawDict(None)
    _Parser(text, filename, inc).parse_body(root, None)
    return _Resolver(root).build(root)


def parse_file(path) -> dict:
    """Parse the dictionary file at *path* (``#include`` relative to its folder)."""
    name = os.fspath(path)
    p = pathlib.Path(name)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise FoamSyntaxError(f"file is not UTF-8 text ({exc.reason})", str(name), 1, 1) from None
    return parse_string(text, filename=str(name), include_dir=p.parent)
