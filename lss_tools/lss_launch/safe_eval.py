"""``$(eval EXPR)`` of the launch frontends: a *simple* Python expression, evaluated without ``eval``.

:func:`safe_eval` walks the expression's AST: literals, arithmetic, comparisons, ``and``/``or``/``not``,
conditional expressions, tuples and lists, and calls of a few built-ins and of :mod:`math`; no names
but those, no attributes but ``math.X``, and bounds on powers and repetitions so that an expression
cannot exhaust the launcher's memory or time.
"""

from __future__ import annotations

import ast
import math
import operator

from lss_launch.errors import SubstitutionError

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: operator.pow,
}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos, ast.Not: operator.not_}
_CMPOPS = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.In: lambda a, b: a in b,
    ast.NotIn: lambda a, b: a not in b,
}
_MATH_NAMES = {
    n: getattr(math, n)
    for n in (
        "pi",
        "e",
        "tau",
        "inf",
        "nan",
        "sqrt",
        "exp",
        "log",
        "log10",
        "log2",
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "atan2",
        "floor",
        "ceil",
        "fabs",
        "hypot",
        "radians",
        "degrees",
        "isclose",
    )
}
_BUILTINS = {f.__name__: f for f in (int, float, str, bool, abs, min, max, round, len)}


def safe_eval(expression: str):
    """Evaluate a simple Python expression, as ``$(eval ...)`` does, without running arbitrary code.

    Allowed: int/float/str/bool/None literals, tuples/lists of them, ``+ - * / // % **``,
    comparisons (also ``in``), ``and or not``, ``A if C else B``, the math functions and
    constants (``pi``, ``sqrt(x)``, ``math.floor(x)``, ...) and ``int float str bool abs min max
    round len``. ros2 launch's ``$(eval)`` runs full Python; lss refuses everything else.
    """
    try:
        tree = ast.parse(expression.strip(), mode="eval")
    except SyntaxError as exc:
        raise SubstitutionError(f"$(eval {expression!r}): not a valid Python expression ({exc.msg})") from None
    evaluator = _Eval(expression)
    evaluator.check(tree.body)  # the whole expression first: also branches that will not be evaluated
    return evaluator.visit(tree.body)


#: the largest integer power (in bits) and the longest repeated string, list or tuple ``$(eval)``
#: builds: far beyond any launch file's need, small enough to take microseconds and kilobytes.
MAX_POWER_BITS = 64_000
MAX_REPEAT_LENGTH = 1_000_000


class _Eval:
    def __init__(self, expression: str):
        self.expression = expression
        self._weights: dict[int, tuple[object, int]] = {}

    def fail(self, node) -> SubstitutionError:
        what = type(node).__name__
        return SubstitutionError(
            f"$(eval {self.expression!r}): {what} is not allowed; lss launch supports only literals, arithmetic, "
            "comparisons, and/or/not, 'A if C else B' and math functions"
        )

    def check(self, node) -> None:
        """Reject anything outside the subset anywhere in the tree, before anything is evaluated."""
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
            return
        if isinstance(node, (ast.Tuple, ast.List)):
            children = node.elts
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            children = [node.left, node.right]
        elif isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            children = [node.operand]
        elif isinstance(node, ast.BoolOp):
            children = node.values
        elif isinstance(node, ast.Compare):
            for op in node.ops:
                if type(op) not in _CMPOPS:
                    raise self.fail(op)
            children = [node.left, *node.comparators]
        elif isinstance(node, ast.IfExp):
            children = [node.test, node.body, node.orelse]
        elif isinstance(node, (ast.Name, ast.Attribute)):
            self.visit(node)  # a name's value is a constant or a function: looking it up runs nothing
            return
        elif isinstance(node, ast.Call) and not node.keywords and isinstance(node.func, (ast.Name, ast.Attribute)):
            if not callable(self.visit(node.func)):
                raise self.fail(node)
            children = node.args
        else:
            raise self.fail(node)
        for child in children:
            self.check(child)

    def visit(self, node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
            return node.value
        if isinstance(node, (ast.Tuple, ast.List)):
            items = [self.visit(e) for e in node.elts]
            return tuple(items) if isinstance(node, ast.Tuple) else items
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            left, right = self.visit(node.left), self.visit(node.right)
            self._bound(node.op, left, right)
            return self._apply(_BINOPS[type(node.op)], left, right)
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return self._apply(_UNARY[type(node.op)], self.visit(node.operand))
        if isinstance(node, ast.BoolOp):
            if isinstance(node.op, ast.And):
                value = True
                for v in node.values:
                    value = self.visit(v)
                    if not value:
                        return value
                return value
            value = False
            for v in node.values:
                value = self.visit(v)
                if value:
                    return value
            return value
        if isinstance(node, ast.Compare):
            left = self.visit(node.left)
            for op, comp in zip(node.ops, node.comparators):
                if type(op) not in _CMPOPS:
                    raise self.fail(op)
                right = self.visit(comp)
                if not self._apply(_CMPOPS[type(op)], left, right):
                    return False
                left = right
            return True
        if isinstance(node, ast.IfExp):
            return self.visit(node.body) if self.visit(node.test) else self.visit(node.orelse)
        if isinstance(node, ast.Name):
            if node.id in _MATH_NAMES:
                return _MATH_NAMES[node.id]
            if node.id in _BUILTINS:
                return _BUILTINS[node.id]
            raise SubstitutionError(
                f"$(eval {self.expression!r}): unknown name {node.id!r} "
                "(strings must be quoted, e.g. \"'$(var mode)' == 'sim'\")"
            )
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "math"
            and node.attr in _MATH_NAMES
        ):
            return _MATH_NAMES[node.attr]
        if isinstance(node, ast.Call) and not node.keywords:
            func = self.visit(node.func)
            if not (func in _MATH_NAMES.values() or func in _BUILTINS.values()) or not callable(func):
                raise self.fail(node)
            return self._apply(func, *[self.visit(a) for a in node.args])
        raise self.fail(node)

    def _bound(self, op, left, right) -> None:
        """Refuse a power or a repetition whose result would take seconds or gigabytes to build."""
        if isinstance(op, ast.Pow) and isinstance(right, (int, float)):
            if abs(right) > 1000:
                raise SubstitutionError(f"$(eval {self.expression!r}): exponent too large")
            if isinstance(left, int) and isinstance(right, int) and left.bit_length() * right > MAX_POWER_BITS:
                raise SubstitutionError(f"$(eval {self.expression!r}): power too large (over {MAX_POWER_BITS} bits)")
        if isinstance(op, ast.Mult):
            for seq, n in ((left, right), (right, left)):
                if (
                    isinstance(seq, (str, list, tuple))
                    and isinstance(n, int)
                    and self._weight(seq) * n > MAX_REPEAT_LENGTH
                ):
                    raise SubstitutionError(
                        f"$(eval {self.expression!r}): repetition too long (over {MAX_REPEAT_LENGTH} items "
                        "once nested lists are expanded, as str() prints them)"
                    )
        if isinstance(op, ast.Add) and isinstance(left, (str, list, tuple)) and isinstance(right, (str, list, tuple)):
            if self._weight(left) + self._weight(right) > MAX_REPEAT_LENGTH:
                raise SubstitutionError(
                    f"$(eval {self.expression!r}): concatenation too long (over {MAX_REPEAT_LENGTH} items)"
                )

    def _weight(self, value) -> int:
        """Items (characters of a string, leaves of a nested list) that ``str(value)`` would print.

        ``[x] * n`` repeats one reference, so a nested repetition costs nothing to build but
        ``str()`` expands it: the weight counts each reference, with a memo per list so that a
        list referenced a thousand times is walked once.
        """
        memo = self._weights
        key = id(value)
        if key in memo:
            return memo[key][1]
        if isinstance(value, str):
            weight = max(1, len(value))
        elif isinstance(value, (list, tuple)):
            weight = 1 + sum(self._weight(item) for item in value)
        else:
            return 1
        memo[key] = (value, weight)  # the value is kept so that its id is not reused while memoized
        return weight

    def _apply(self, func, *args):
        try:
            return func(*args)
        except Exception as exc:  # TypeError, ZeroDivisionError, ValueError, OverflowError
            raise SubstitutionError(f"$(eval {self.expression!r}): {type(exc).__name__}: {exc}") from None
