"""The ``${...}`` expressions of a xacro file: a small grammar, checked and evaluated by us.

xacro itself hands the text of every ``${...}`` to Python's ``eval``; a hand file may come from
anywhere, so underact parses each expression with :mod:`ast` (``mode="eval"``), accepts only the
grammar below and evaluates the tree itself. Nothing is ever compiled or executed.

Accepted:

* literals: numbers (``int``, ``float``), strings, ``True``, ``False``, ``None``, and tuples,
  lists and dicts of expressions;
* names of xacro properties and macro parameters, and ``ns.name`` for a property of a namespace
  made by ``<xacro:include ns="ns">``;
* arithmetic ``+ - * / // % **`` and unary ``+ -``; ``+`` and ``*`` also join and repeat
  strings, lists and tuples;
* comparisons (chained too) ``== != < <= > >= in not in is is not``; ``and``, ``or``, ``not``;
  ``a if c else b``;
* subscripts and slices of strings, lists, tuples and dicts: ``p[0]``, ``p['key']``, ``p[1:3]``;
* calls, without keywords, of :data:`FUNCTIONS` (also as ``math.f`` for the functions of
  Python's ``math``, and ``python.f`` for the built-ins), the constants :data:`CONSTANTS` (also
  ``math.pi`` ...), and ``xacro.fatal(message)``, which stops the expansion with ``message``.

Refused: everything else (attribute access on anything but a namespace, comprehensions,
lambdas, f-strings, keyword arguments, ``*args``, walrus, bit operations, any name or
attribute starting with ``_``, the names of Python built-ins and of xacro's other functions).
Sizes are bounded: :data:`MAX_EXPRESSION_CHARS`, :data:`MAX_DEPTH`, :data:`MAX_VALUE_SIZE`,
:data:`MAX_INT_BITS`; an operation that would exceed them is refused before it is computed.
"""

from __future__ import annotations

import ast
import builtins
import functools
import math
from collections.abc import Callable
from typing import Any, Protocol

#: Longest expression text [characters].
MAX_EXPRESSION_CHARS = 10_000
#: Deepest expression tree (nested operations).
MAX_DEPTH = 64
#: Largest value an expression may make: characters of a string, items (and their own sizes)
#: of a list, tuple or dict.
MAX_VALUE_SIZE = 1_000_000
#: Largest integer [bits] an expression may make.
MAX_INT_BITS = 4096
#: Deepest nesting of lists, tuples and dicts in a value.
MAX_NESTING = 32

_MATH_FUNCTIONS = (
    "acos",
    "acosh",
    "asin",
    "asinh",
    "atan",
    "atan2",
    "atanh",
    "ceil",
    "copysign",
    "cos",
    "cosh",
    "degrees",
    "erf",
    "erfc",
    "exp",
    "expm1",
    "fabs",
    "floor",
    "fmod",
    "hypot",
    "isclose",
    "isfinite",
    "isinf",
    "isnan",
    "log",
    "log10",
    "log1p",
    "log2",
    "pow",
    "radians",
    "remainder",
    "sin",
    "sinh",
    "sqrt",
    "tan",
    "tanh",
    "trunc",
)
_MATH_CONSTANTS = ("pi", "e", "tau", "inf", "nan")
_PYTHON_FUNCTIONS = ("abs", "bool", "float", "int", "len", "max", "min", "round", "str")

#: Names of the functions an expression may call.
FUNCTIONS = tuple(sorted((*_MATH_FUNCTIONS, *_PYTHON_FUNCTIONS)))
#: Names of the constants an expression may use.
CONSTANTS = _MATH_CONSTANTS
#: Namespaces of built-ins: ``math.sin``, ``python.abs``, ``xacro.fatal``.
BUILTIN_NAMESPACES = ("math", "python", "xacro")

#: Built-in Python and xacro names that an expression may not use (refused by name, so the
#: message says why rather than "not defined").
_DENIED_NAMES = frozenset(
    {n for n in dir(builtins) if n not in FUNCTIONS and n not in ("True", "False", "None")}
    | {"load_yaml", "abs_filename", "dotify", "tokenize", "arg", "fatal"}
)

_NUMBER = (int, float)
_SEQUENCE = (str, list, tuple)
_BINARY = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.Pow: "**",
}
_COMPARE: dict[type, Callable[[Any, Any], Any]] = {
    ast.Eq: lambda a, b: a == b,
    ast.NotEq: lambda a, b: a != b,
    ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b,
    ast.Gt: lambda a, b: a > b,
    ast.GtE: lambda a, b: a >= b,
    ast.Is: lambda a, b: a is b,
    ast.IsNot: lambda a, b: a is not b,
    ast.In: lambda a, b: _contains(b, a),
    ast.NotIn: lambda a, b: not _contains(b, a),
}
_ALLOWED_NODES = (
    ast.Expression,
    ast.Constant,
    ast.Name,
    ast.Load,
    ast.Attribute,
    ast.BinOp,
    ast.UnaryOp,
    ast.UAdd,
    ast.USub,
    ast.Not,
    ast.BoolOp,
    ast.And,
    ast.Or,
    ast.Compare,
    ast.IfExp,
    ast.Subscript,
    ast.Slice,
    ast.Call,
    ast.Tuple,
    ast.List,
    ast.Dict,
    *_BINARY,
    *_COMPARE,
)
_GRAMMAR_HINT = (
    "allowed: numbers, strings, property names, + - * / // % **, comparisons, and/or/not, "
    "'a if c else b', subscripts, and calls of the math functions and abs/min/max/round/int/"
    "float/str/bool/len (see docs/hand-format.md)"
)


class ExpressionError(Exception):
    """An expression is refused by the grammar, or its evaluation failed; ``str()`` says why."""


class FatalCalled(ExpressionError):
    """The file called ``xacro.fatal(message)``."""


class Symbols(Protocol):
    """How an expression reads the xacro properties in scope."""

    def lookup(self, name: str) -> object:
        """The value of property ``name``, or :data:`MISSING`."""

    def is_namespace(self, value: object) -> bool:
        """Whether ``value`` is a namespace made by ``<xacro:include ns=...>``."""

    def member(self, namespace: object, name: str) -> object:
        """The value of property ``name`` of ``namespace``, or :data:`MISSING`."""


MISSING = object()


def shown(text: str, limit: int = 80) -> str:
    """``text`` quoted for a message, control characters escaped, cut to ``limit``."""
    cut = text if len(text) <= limit else text[: limit - 3] + "..."
    return repr(cut)


@functools.lru_cache(maxsize=4096)
def parse_expression(text: str) -> ast.Expression:
    """The checked syntax tree of the expression ``text`` (the inside of ``${...}``).

    Raises:
        ExpressionError: the text is too long, not an expression, or outside the grammar.
    """
    source = text.strip()
    if len(source) > MAX_EXPRESSION_CHARS:
        raise ExpressionError(
            f"the expression is {len(source)} characters long, over the limit of "
            f"{MAX_EXPRESSION_CHARS}"
        )
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"not a valid expression ({exc.msg})") from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError("not a valid expression (too deeply nested or malformed)") from None
    _check_tree(tree)
    return tree


def _check_tree(tree: ast.Expression) -> None:
    """Refuse a tree outside the grammar, with the most telling reason: a name starting with
    ``_``, else a kind of node outside the grammar, else the outermost node refused."""
    nodes: list[ast.AST] = []
    level: list[ast.AST] = [tree]
    for _ in range(MAX_DEPTH + 1):
        nodes += level
        level = [child for node in level for child in ast.iter_child_nodes(node)]
        if not level:
            break
    else:
        raise ExpressionError(f"the expression is nested more than {MAX_DEPTH} levels deep")
    for node in nodes:
        if isinstance(node, ast.Name) and node.id.startswith("_"):
            _check_name(node.id)
        if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
            _check_attribute(node)
    for node in nodes:
        if not isinstance(node, _ALLOWED_NODES):
            raise ExpressionError(f"{_describe(node)} is not allowed; {_GRAMMAR_HINT}")
    for node in nodes:
        _check_node(node)


def _check_node(node: ast.AST) -> None:
    if not isinstance(node, _ALLOWED_NODES):
        raise ExpressionError(f"{_describe(node)} is not allowed; {_GRAMMAR_HINT}")
    if isinstance(node, ast.Constant):
        if type(node.value) not in (int, float, str, bool, type(None)):
            raise ExpressionError(f"the literal {node.value!r} is not allowed; {_GRAMMAR_HINT}")
        if isinstance(node.value, int) and node.value.bit_length() > MAX_INT_BITS:
            raise ExpressionError(f"an integer literal has more than {MAX_INT_BITS} bits")
        if isinstance(node.value, str) and len(node.value) > MAX_VALUE_SIZE:
            raise ExpressionError(f"a string literal is longer than {MAX_VALUE_SIZE} characters")
    elif isinstance(node, ast.Name):
        _check_name(node.id)
    elif isinstance(node, ast.Attribute):
        _check_attribute(node)
    elif isinstance(node, ast.Call):
        _check_call(node)
    elif isinstance(node, ast.Dict) and any(key is None for key in node.keys):
        raise ExpressionError(f"'**' in a dict is not allowed; {_GRAMMAR_HINT}")


def _check_name(name: str) -> None:
    if name.startswith("_"):
        raise ExpressionError(f"the name {name!r} is not allowed: names may not start with '_'")
    if name in _DENIED_NAMES:
        raise ExpressionError(
            f"the name {name!r} is not allowed (it is a Python or xacro built-in that is not "
            f"plain data); {_GRAMMAR_HINT}"
        )


def _check_attribute(node: ast.Attribute) -> None:
    if node.attr.startswith("_"):
        raise ExpressionError(
            f"the attribute {node.attr!r} is not allowed: names may not start with '_'"
        )
    if not isinstance(node.value, ast.Name | ast.Attribute):
        raise ExpressionError(
            f"attribute access ('.{node.attr}') is allowed only on a namespace of "
            "<xacro:include ns=...> or on math./python."
        )
    if isinstance(node.value, ast.Name) and node.value.id in BUILTIN_NAMESPACES:
        _builtin_member(node.value.id, node.attr)  # raises if not allowed


def _check_call(node: ast.Call) -> None:
    if node.keywords:
        raise ExpressionError(f"keyword arguments are not allowed; {_GRAMMAR_HINT}")
    if any(isinstance(arg, ast.Starred) for arg in node.args):
        raise ExpressionError(f"'*' arguments are not allowed; {_GRAMMAR_HINT}")
    func = node.func
    if isinstance(func, ast.Name):
        if func.id not in FUNCTIONS:
            raise ExpressionError(
                f"calling {func.id!r} is not allowed; callable: {', '.join(FUNCTIONS)}, xacro.fatal"
            )
    elif not (
        isinstance(func, ast.Attribute)
        and isinstance(func.value, ast.Name)
        and func.value.id in BUILTIN_NAMESPACES
    ):
        raise ExpressionError(
            f"only the functions {', '.join(FUNCTIONS)} and xacro.fatal may be called"
        )
    elif not callable(_builtin_member(func.value.id, func.attr)):
        raise ExpressionError(f"{func.value.id}.{func.attr} is a constant, not a function")


def _describe(node: ast.AST) -> str:
    names = {
        ast.ListComp: "a list comprehension",
        ast.SetComp: "a set comprehension",
        ast.DictComp: "a dict comprehension",
        ast.GeneratorExp: "a generator expression",
        ast.Lambda: "a lambda",
        ast.JoinedStr: "an f-string",
        ast.NamedExpr: "':='",
        ast.Starred: "'*'",
        ast.Set: "a set",
        ast.Await: "'await'",
        ast.Yield: "'yield'",
        ast.YieldFrom: "'yield from'",
        ast.BitAnd: "'&'",
        ast.BitOr: "'|'",
        ast.BitXor: "'^'",
        ast.LShift: "'<<'",
        ast.RShift: "'>>'",
        ast.Invert: "'~'",
        ast.MatMult: "'@'",
    }
    return names.get(type(node), f"'{type(node).__name__}'")


# --- evaluation ---------------------------------------------------------------------------


def _fatal(*parts: object) -> None:
    raise FatalCalled("xacro.fatal: " + " ".join(str(p) for p in parts))


def _round(value: object, digits: object = None) -> object:
    if digits is None:
        return round(value)  # type: ignore[call-overload]
    if not isinstance(digits, int) or abs(digits) > 400:
        raise ExpressionError("round(x, n) needs an integer n with |n| <= 400")
    return round(value, digits)  # type: ignore[call-overload]


def _str(value: object = "") -> str:
    _check_value(value)  # bounds the text str() makes of a container
    return str(value)


def _math(name: str) -> Callable[..., object]:
    function = getattr(math, name)

    def call(*args: object) -> object:
        for arg in args:
            if not isinstance(arg, _NUMBER):
                raise ExpressionError(f"{name}() takes numbers, not {type(arg).__name__}")
        return function(*args)

    return call


_PYTHON: dict[str, Any] = {
    "abs": abs,
    "bool": bool,
    "float": float,
    "int": int,
    "len": len,
    "max": max,
    "min": min,
    "round": _round,
    "str": _str,
}
_MATH: dict[str, Any] = {name: _math(name) for name in _MATH_FUNCTIONS}
_MATH.update({name: getattr(math, name) for name in _MATH_CONSTANTS})
_GLOBALS: dict[str, Any] = {**_MATH, **_PYTHON}
_NAMESPACES: dict[str, dict[str, Any]] = {
    "math": _MATH,
    "python": _PYTHON,
    "xacro": {"fatal": _fatal},
}


def _builtin_member(namespace: str, name: str) -> Any:
    members = _NAMESPACES[namespace]
    if name not in members:
        reason = {
            "load_yaml": "it reads files",
            "abs_filename": "it names files outside the document",
            "arg": "use $(arg name)",
        }.get(name, "it is not in the allowed set")
        raise ExpressionError(
            f"{namespace}.{name} is not allowed ({reason}); {namespace}. offers: "
            f"{', '.join(sorted(members))}"
        )
    return members[name]


def evaluate(text: str, symbols: Symbols) -> object:
    """The value of the expression ``text`` with the properties ``symbols``.

    Raises:
        ExpressionError: the expression is refused, a name is undefined or not plain data, an
            operation fails (division by zero, a type mismatch) or would exceed a limit.
    """
    tree = parse_expression(text)
    return _Evaluator(symbols).value(tree.body)


class _Evaluator:
    def __init__(self, symbols: Symbols) -> None:
        self.symbols = symbols

    def value(self, node: ast.expr) -> Any:
        result = self._value(node)
        _check_value(result)
        return result

    def _value(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            return self._name(node.id)
        if isinstance(node, ast.Attribute):
            return self._attribute(node)
        if isinstance(node, ast.BinOp):
            return _binary(type(node.op), self.value(node.left), self.value(node.right))
        if isinstance(node, ast.UnaryOp):
            return _unary(node.op, self.value(node.operand))
        if isinstance(node, ast.BoolOp):
            return self._boolean(node)
        if isinstance(node, ast.Compare):
            return self._compare(node)
        if isinstance(node, ast.IfExp):
            return self.value(node.body if _truth(self.value(node.test)) else node.orelse)
        if isinstance(node, ast.Subscript):
            return self._subscript(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Tuple):
            return tuple(self.value(e) for e in node.elts)
        if isinstance(node, ast.List):
            return [self.value(e) for e in node.elts]
        if isinstance(node, ast.Dict):
            keys = [self.value(k) for k in node.keys if k is not None]
            values = [self.value(v) for v in node.values]
            return _guard(lambda: dict(zip(keys, values, strict=True)))
        raise ExpressionError(f"{_describe(node)} is not allowed; {_GRAMMAR_HINT}")

    def _name(self, name: str) -> Any:
        found = self.symbols.lookup(name)
        if found is MISSING:
            if name in _GLOBALS:
                return _GLOBALS[name]
            if name in _NAMESPACES:
                raise ExpressionError(f"{name!r} is a namespace, not a value")
            raise ExpressionError(f"name {name!r} is not defined")
        if self.symbols.is_namespace(found):
            raise ExpressionError(f"{name!r} is a namespace, not a value; write {name}.property")
        return _plain(name, found)

    def _namespace(self, node: ast.expr) -> Any:
        """The namespace that ``node`` names (a name or ``a.b``), for attribute access."""
        if isinstance(node, ast.Name):
            found = self.symbols.lookup(node.id)
            if found is MISSING:
                raise ExpressionError(f"name {node.id!r} is not defined")
        elif isinstance(node, ast.Attribute):
            found = self.symbols.member(self._namespace(node.value), node.attr)
            if found is MISSING:
                raise ExpressionError(f"namespace has no property {node.attr!r}")
        else:
            raise ExpressionError("attribute access is allowed only on a namespace")
        if not self.symbols.is_namespace(found):
            raise ExpressionError(
                "attribute access is allowed only on a namespace of <xacro:include ns=...>"
            )
        return found

    def _attribute(self, node: ast.Attribute) -> Any:
        base = node.value
        root = base.id if isinstance(base, ast.Name) else None
        if root in _NAMESPACES and self.symbols.lookup(root) is MISSING:
            member = _builtin_member(root, node.attr)
            if callable(member):
                raise ExpressionError(f"{root}.{node.attr} is a function, not a value")
            return member
        namespace = self._namespace(base)
        found = self.symbols.member(namespace, node.attr)
        if found is MISSING:
            raise ExpressionError(f"namespace has no property {node.attr!r}")
        if self.symbols.is_namespace(found):
            raise ExpressionError(f"{node.attr!r} is a namespace, not a value")
        return _plain(node.attr, found)

    def _boolean(self, node: ast.BoolOp) -> Any:
        result: Any = None
        for operand in node.values:
            result = self.value(operand)
            truth = _truth(result)
            if isinstance(node.op, ast.And) and not truth:
                return result
            if isinstance(node.op, ast.Or) and truth:
                return result
        return result

    def _compare(self, node: ast.Compare) -> bool:
        left = self.value(node.left)
        for op, right_node in zip(node.ops, node.comparators, strict=True):
            right = self.value(right_node)
            compare = _COMPARE[type(op)]
            if not _truth(_guard(lambda c=compare, a=left, b=right: c(a, b))):  # type: ignore[misc]
                return False
            left = right
        return True

    def _subscript(self, node: ast.Subscript) -> Any:
        container = self.value(node.value)
        if not isinstance(container, str | list | tuple | dict):
            raise ExpressionError(f"a {type(container).__name__} cannot be subscripted")
        index_node = node.slice
        if isinstance(index_node, ast.Slice):
            parts = [
                self.value(p) if p is not None else None
                for p in (index_node.lower, index_node.upper, index_node.step)
            ]
            if not all(p is None or isinstance(p, int) for p in parts):
                raise ExpressionError("slice bounds must be integers")
            index: Any = slice(*parts)
        else:
            index = self.value(index_node)
        return _guard(lambda: container[index])

    def _call(self, node: ast.Call) -> Any:
        func = node.func
        if isinstance(func, ast.Name):
            if self.symbols.lookup(func.id) is not MISSING:
                raise ExpressionError(f"{func.id!r} is a property, not a function")
            function = _GLOBALS[func.id]
        else:
            assert isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name)
            if self.symbols.lookup(func.value.id) is not MISSING:
                raise ExpressionError(f"{func.value.id!r} is a property, not a namespace")
            function = _builtin_member(func.value.id, func.attr)
        args = [self.value(a) for a in node.args]
        return _guard(lambda: function(*args))


def _plain(name: str, value: object) -> object:
    """``value`` of property ``name`` if it is plain data (numbers, strings, containers)."""
    try:
        _check_value(value)
    except ExpressionError as exc:
        raise ExpressionError(f"property {name!r} cannot be used in an expression: {exc}") from None
    return value


def _truth(value: object) -> bool:
    return bool(value)


def _contains(container: object, item: object) -> bool:
    if isinstance(container, str):
        if not isinstance(item, str):
            raise ExpressionError("'in <string>' needs a string on the left")
        return item in container
    if isinstance(container, list | tuple | dict):
        return item in container
    raise ExpressionError(
        f"'in' needs a string, list, tuple or dict, not {type(container).__name__}"
    )


def _guard(compute: Callable[[], Any]) -> Any:
    """``compute()``, with Python's errors turned into :class:`ExpressionError`."""
    try:
        return compute()
    except ExpressionError:
        raise
    except ZeroDivisionError:
        raise ExpressionError("division by zero") from None
    except OverflowError:
        raise ExpressionError("numeric overflow (the result is too large)") from None
    except (TypeError, ValueError, IndexError, KeyError) as exc:
        message = str(exc.args[0]) if exc.args else type(exc).__name__
        if isinstance(exc, KeyError):
            message = f"no key {shown(repr(exc.args[0]) if exc.args else '')}"
        elif isinstance(exc, IndexError):
            message = "index out of range"
        raise ExpressionError(message[:200]) from None


def _unary(op: ast.unaryop, value: Any) -> Any:
    if isinstance(op, ast.Not):
        return not _truth(value)
    if not isinstance(value, _NUMBER):
        raise ExpressionError(f"unary '-'/'+' takes a number, not {type(value).__name__}")
    return -value if isinstance(op, ast.USub) else +value


def _binary(op: type[ast.operator], left: Any, right: Any) -> Any:
    symbol = _BINARY[op]
    numbers = isinstance(left, _NUMBER) and isinstance(right, _NUMBER)
    if op is ast.Add and not numbers:
        if type(left) is type(right) and isinstance(left, _SEQUENCE):
            _check_size(_size(left) + _size(right))
            return left + right
    elif op is ast.Mult and not numbers:
        if isinstance(left, int) and isinstance(right, _SEQUENCE):
            left, right = right, left
        if isinstance(left, _SEQUENCE) and isinstance(right, int):
            _check_size(_size(left) * max(right, 0))
            return left * right
    elif numbers:
        if op is ast.Mult and isinstance(left, int) and isinstance(right, int):
            _check_bits(left.bit_length() + right.bit_length())
        if op is ast.Pow:
            return _power(left, right)
        return _guard(lambda: _ARITHMETIC[op](left, right))
    raise ExpressionError(
        f"'{symbol}' is not defined for {type(left).__name__} and {type(right).__name__}"
    )


_ARITHMETIC: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.FloorDiv: lambda a, b: a // b,
    ast.Mod: lambda a, b: a % b,
}


def _power(base: Any, exponent: Any) -> Any:
    if isinstance(base, int) and isinstance(exponent, int):
        if exponent < 0:
            return _guard(lambda: float(base) ** exponent)
        if abs(base) > 1:
            _check_bits(exponent * base.bit_length())
        return base**exponent
    result = _guard(lambda: float(base) ** float(exponent))
    if isinstance(result, complex):
        raise ExpressionError("the power has no real value (a negative base, fractional exponent)")
    return result


def _check_bits(bits: int) -> None:
    if bits > MAX_INT_BITS:
        raise ExpressionError(
            f"the result would be an integer of about {bits} bits, over the limit of {MAX_INT_BITS}"
        )


def _check_size(size: int) -> None:
    if size > MAX_VALUE_SIZE:
        raise ExpressionError(
            f"the result would have {size} characters or items, over the limit of {MAX_VALUE_SIZE}"
        )


def _size(value: object, depth: int = 0, seen: dict[int, int] | None = None) -> int:
    """Characters of a string, items (with their own sizes) of a container, 1 otherwise.

    A container that holds the same object twice counts it twice (``str()`` would write it
    twice), but its size is computed once (``seen``), so a value built by doubling is measured
    in time proportional to its distinct parts.
    """
    if isinstance(value, str):
        return len(value)
    if isinstance(value, bool | float | type(None)):
        return 1
    if isinstance(value, int):
        _check_bits(value.bit_length())
        return 1 + value.bit_length() // 8
    if isinstance(value, list | tuple | dict):
        if depth > MAX_NESTING:
            raise ExpressionError(f"a value nested more than {MAX_NESTING} levels deep")
        seen = {} if seen is None else seen
        known = seen.get(id(value))
        if known is not None:
            return known
        items = [*value.keys(), *value.values()] if isinstance(value, dict) else value
        total = 1
        for item in items:
            total += _size(item, depth + 1, seen)
            if total > MAX_VALUE_SIZE:
                _check_size(total)
        seen[id(value)] = total
        return total
    raise ExpressionError(f"a value of type {type(value).__name__} is not plain data")


def _check_value(value: object) -> None:
    """Refuse values that are not plain data or are over the size limits."""
    _check_size(_size(value))
