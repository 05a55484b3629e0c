"""Substitutions of the ROS 2 launch frontends: ``$(var NAME)``, ``$(env NAME)``, ...

Parsing follows the grammar of ``launch/frontend/grammar.lark``:

* Outside a substitution everything is literal text, except ``$(`` (starts a
  substitution) and ``\\X`` (the character X, e.g. ``\\$(`` for a literal ``$(``).
* ``$(NAME ARG ARG ...)``: NAME is a letter followed by letters, digits, ``_``
  or ``-``; arguments are separated by exactly one space. An argument is either
  unquoted (no spaces, quotes or parentheses; may contain nested
  substitutions) or a whole ``'...'`` / ``"..."`` template, which may contain
  spaces, the other quote, parentheses and nested substitutions.

Supported substitutions (anything else is an error):

=====================  ===================================================
``$(var NAME [DEF])``  launch configuration NAME (an ``arg`` or ``let``), DEF if unset
``$(env NAME [DEF])``  environment variable NAME; DEF if unset; error if unset and no DEF
``$(find-pkg-share P)`` the share directory of package P (see :mod:`.executables`)
``$(dirname)``         absolute directory of the current launch file
``$(filename)``        absolute path of the current launch file
``$(eval EXPR)``       a *simple* Python expression (see :func:`safe_eval`), printed with ``str()``
=====================  ===================================================
"""

from __future__ import annotations

import os
import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from lss_launch.errors import SubstitutionError
from lss_launch.safe_eval import safe_eval


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class Subst:
    name: str
    args: tuple[Parts, ...]


Part = Text | Subst
Parts = tuple[Part, ...]

#: name -> (min args, max args)
SUPPORTED = {
    "var": (1, 2),
    "env": (1, 2),
    "find-pkg-share": (1, 1),
    "dirname": (0, 0),
    "filename": (0, 0),
    "eval": (1, 1),
}

#: Substitutions of ros2 launch that lss does not implement (for a better error message).
KNOWN_UNSUPPORTED = (
    "anon",
    "command",
    "find-exec",
    "exec-in-pkg",
    "find-pkg-prefix",
    "optenv",
    "not",
    "and",
    "or",
    "any",
    "all",
    "equals",
    "not-equals",
    "if",
    "path-join",
    "string-join",
    "file-content",
    "index",
    "for-var",
    "param",
    "launch-log-dir",
    "log-dir",
    "is-empty",
    "not-empty",
)


# ----------------------------------------------------------------------------- parsing


def _is_ident_start(c: str) -> bool:
    return c.isascii() and c.isalpha()


def _is_ident_char(c: str) -> bool:
    return c.isascii() and (c.isalnum() or c in "_-")


class _Parser:
    def __init__(self, text: str):
        self.s = text
        self.n = len(text)

    def error(self, i: int, what: str) -> SubstitutionError:
        return SubstitutionError(f"{what} at character {i + 1} of {self.s!r}")

    def scan(self, i: int, stop: str, quote: str | None) -> tuple[Parts, int]:
        """The one scanning loop: text, ``\\X`` escapes and nested substitutions from ``i`` up to the
        first character of ``stop`` (or the end); returns the parts and the index of that character."""
        parts: list = []
        buf: list = []
        s, n = self.s, self.n

        def flush():
            if buf:
                parts.append(Text("".join(buf)))
                buf.clear()

        while i < n:
            c = s[i]
            if c == "\\" and i + 1 < n:
                buf.append(s[i + 1])
                i += 2
            elif c == "$" and i + 1 < n and s[i + 1] == "(":
                flush()
                sub, i = self.substitution(i, quote)
                parts.append(sub)
            elif c in stop:
                break
            else:
                buf.append(c)
                i += 1
        flush()
        return tuple(parts), i

    def template(self, i: int, quote: str | None) -> tuple[Parts, int]:
        """Text up to the end (quote None) or up to the closing ``quote`` (returned index: after it)."""
        parts, i = self.scan(i, quote or "", quote)
        if quote is None:
            return parts, i
        if i >= self.n:
            raise self.error(i, f"missing closing {quote}")
        return parts, i + 1

    def substitution(self, i: int, quote: str | None) -> tuple[Subst, int]:
        start = i
        i += 2  # "$("
        j = i
        if j >= self.n or not _is_ident_start(self.s[j]):
            raise self.error(j, "expected a substitution name after '$('")
        while j < self.n and _is_ident_char(self.s[j]):
            j += 1
        name = self.s[i:j]
        args = []
        i = j
        while True:
            if i >= self.n:
                raise self.error(start, f"unterminated substitution $({name} ...")
            c = self.s[i]
            if c == ")":
                return Subst(name, tuple(args)), i + 1
            if c != " ":
                raise self.error(i, f"unexpected {c!r} in $({name} ...)")
            i += 1
            arg, i = self.argument(i, quote, name)
            args.append(arg)

    def argument(self, i: int, quote: str | None, name: str) -> tuple[Parts, int]:
        """One argument of a substitution: a whole quoted template, or unquoted text up to a space or
        parenthesis (a quote there is an error, as in the upstream grammar)."""
        s, n = self.s, self.n
        if i < n and quote is None and s[i] in "'\"":
            return self.template(i + 1, s[i])
        parts, i = self.scan(i, " ()'\"" if quote is None else " ()" + quote, quote)
        if i < n and s[i] in "'\"":
            raise self.error(i, f"quote inside an unquoted argument of $({name} ...): quote the whole argument")
        if not parts:
            raise self.error(i, f"empty argument in $({name} ...) (arguments are separated by one space)")
        return parts, i


def parse(text: str) -> Parts:
    """Parse a string with embedded substitutions into parts; checks names and argument counts."""
    if not isinstance(text, str):
        raise SubstitutionError(f"expected a string, got {type(text).__name__}")
    if text == "":
        return (Text(""),)
    parts, _ = _Parser(text).template(0, None)
    _check(parts)
    return parts


def _check(parts: Parts) -> None:
    for p in parts:
        if isinstance(p, Subst):
            if p.name not in SUPPORTED:
                if p.name in KNOWN_UNSUPPORTED:
                    raise SubstitutionError(
                        f"$({p.name} ...) is a ros2 launch substitution that lss launch does not support "
                        f"(supported: {', '.join(SUPPORTED)})"
                    )
                raise SubstitutionError(f"unknown substitution $({p.name} ...) (supported: {', '.join(SUPPORTED)})")
            lo, hi = SUPPORTED[p.name]
            if not lo <= len(p.args) <= hi:
                want = str(lo) if lo == hi else f"{lo} or {hi}"
                raise SubstitutionError(f"$({p.name} ...) takes {want} argument(s), got {len(p.args)}")
            for a in p.args:
                _check(a)


def has_substitutions(parts: Parts) -> bool:
    return any(isinstance(p, Subst) for p in parts)


def plain_text(parts: Parts) -> str:
    """The text of parts that hold no substitution."""
    assert not has_substitutions(parts)
    return "".join(p.text for p in parts)


# ----------------------------------------------------------------------------- evaluation


@dataclass
class Context:
    """What substitutions read: launch configurations, environment, current file, package lookup."""

    configs: dict
    environ: Mapping[str, str]
    current_file: str | None
    find_pkg_share: Callable[[str], str]


def evaluate(parts: Parts, ctx: Context) -> str:
    return "".join(p.text if isinstance(p, Text) else _perform(p, ctx) for p in parts)


def _perform(sub: Subst, ctx: Context) -> str:
    args = sub.args
    if sub.name == "var":
        name = evaluate(args[0], ctx)
        if name in ctx.configs:
            return ctx.configs[name]
        if len(args) == 2:
            return evaluate(args[1], ctx)
        raise SubstitutionError(f"launch configuration {name!r} does not exist (declare it with an arg or let)")
    if sub.name == "env":
        name = evaluate(args[0], ctx)
        if name in ctx.environ:
            return ctx.environ[name]
        if len(args) == 2:
            return evaluate(args[1], ctx)
        raise SubstitutionError(f"environment variable {name!r} does not exist (give a default: $(env {name} DEFAULT))")
    if sub.name == "find-pkg-share":
        return ctx.find_pkg_share(evaluate(args[0], ctx))
    if sub.name in ("dirname", "filename"):
        if ctx.current_file is None:
            raise SubstitutionError(f"$({sub.name}) used outside of a launch file")
        return os.path.dirname(ctx.current_file) if sub.name == "dirname" else ctx.current_file
    if sub.name == "eval":
        return str(safe_eval(evaluate(args[0], ctx)))
    raise SubstitutionError(f"unknown substitution $({sub.name} ...)")  # pragma: no cover (checked by parse)


def split_command_line(parts: Parts) -> list:
    """Split parsed parts into arguments like ros2 launch's ``args``/``cmd`` attributes.

    Literal text is split with :func:`shlex.split` (so quotes group words); the value of a
    substitution is never split, and it joins the text it touches (``$(var a)/b`` is one
    argument, ``$(var a) b`` two). Returns a list of ``Parts``, one per argument.
    """
    result: list = []
    current: list = []

    def close():
        nonlocal current
        result.append(tuple(current))
        current = []

    for p in parts:
        if isinstance(p, Subst):
            current.append(p)
            continue
        try:
            tokens = shlex.split(p.text)
        except ValueError as exc:
            raise SubstitutionError(f"cannot split {p.text!r} into arguments: {exc}") from None
        if not tokens:
            if p.text:  # whitespace only: separates what is around it
                if current:
                    close()
            continue
        if p.text[0].isspace() and current:
            close()
        current.append(Text(tokens[0]))
        if len(tokens) > 1:
            close()
            for t in tokens[1:-1]:
                result.append((Text(t),))
            current.append(Text(tokens[-1]))
        if p.text[-1].isspace():
            close()
    if current:
        close()
    return result


__all__ = [
    "SUPPORTED",
    "Context",
    "Parts",
    "Subst",
    "SubstitutionError",
    "Text",
    "evaluate",
    "has_substitutions",
    "parse",
    "plain_text",
    "safe_eval",
    "split_command_line",
]
