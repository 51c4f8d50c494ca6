"""The constants of kernels/types.h and kernels/light_kinds.h (the light kinds' numbers, generated from
core/lights/<kind>.py) as the host reads them: one parser, so a number both sides use has one definition, the
header's. core/gpu_types.py takes every integer constant (light, emitter, closure, instance and
path flags, texture modes, ...) and the luminance weights from here, core/svm.py the shader-program opcodes;
tests/core/test_layout.py compares every value with what the OpenCL compiler makes of the same header."""

import ast
import re
from functools import lru_cache
from pathlib import Path

TYPES_H = Path(__file__).resolve().parent.parent / "kernels" / "types.h"
HEADERS = (TYPES_H, TYPES_H.parent / "light_kinds.h")  # types.h first: a header's own constants may use its names

_DEFINE = re.compile(r"^\s*#\s*define\s+(\w+)\b(?!\()[ \t]*(.*?)\s*$", re.M)  # object-like only: no NAME(
_INT = re.compile(r"\b(0[xX][0-9a-fA-F]+|\d+)[uU]?\b")
_FLOAT3 = re.compile(r"^\(float3\)\s*\(([^()]*)\)$")
_FLOAT = re.compile(r"^[-+]?(\d+\.\d*|\.\d+|\d+)([eE][-+]?\d+)?[fF]?$")
_OPS = {ast.BitOr: lambda a, b: a | b, ast.BitAnd: lambda a, b: a & b, ast.BitXor: lambda a, b: a ^ b,
        ast.LShift: lambda a, b: a << b, ast.RShift: lambda a, b: a >> b, ast.Add: lambda a, b: a + b,
        ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b}
_UNARY = {ast.USub: lambda a: -a, ast.UAdd: lambda a: a, ast.Invert: lambda a: ~a}


class HeaderError(ValueError):
    """The headers define one name twice with different values."""


def parse_defines(text):
    """{name: value} of the object-like #defines in C source `text` that are integer expressions (decimal or hex
    literals with an optional u suffix, other such names, | & ^ << >> + - * ~ and parentheses), float literals, or
    `(float3)(a, b, c)` (a tuple of three floats). Other values (empty, casts, code) are left out."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    raw = {}
    for name, value in _DEFINE.findall(text):
        if name in raw and raw[name] != value:
            raise HeaderError(f"{name} is defined twice: {raw[name]!r} and {value!r}")
        raw[name] = value
    values = {}

    def evaluate(name, seen=()):
        if name in values:
            return values[name]
        if name not in raw or name in seen:
            return None
        value = raw[name]
        m = _FLOAT3.match(value)
        if m:
            parts = [p.strip() for p in m.group(1).split(",")]
            result = tuple(float(p.rstrip("fF")) for p in parts) if all(_FLOAT.match(p) for p in parts) else None
        elif _FLOAT.match(value) and not _INT.fullmatch(value):
            result = float(value.rstrip("fF"))
        else:
            result = _integer(value, lambda other: evaluate(other, seen + (name,)))
        if result is not None:
            values[name] = result
        return result

    for name in raw:
        evaluate(name)
    return values


def _integer(expression, lookup):
    """The value of a C integer expression of literals and names (lookup(name) -> int or None), or None."""
    try:
        tree = ast.parse(_INT.sub(lambda m: str(int(m.group(1), 0)), expression), mode="eval")
    except SyntaxError:
        return None

    def value(node):
        if isinstance(node, ast.Expression):
            return value(node.body)
        if isinstance(node, ast.Constant) and type(node.value) is int:
            return node.value
        if isinstance(node, ast.Name):
            v = lookup(node.id)
            return v if type(v) is int else None
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            a, b = value(node.left), value(node.right)
            return None if a is None or b is None else _OPS[type(node.op)](a, b)
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            a = value(node.operand)
            return None if a is None else _UNARY[type(node.op)](a)
        return None

    return value(tree)


@lru_cache(maxsize=None)
def header_constants():
    """The constants of HEADERS (parse_defines, as one text: a name defined by two of them must agree), read once."""
    return parse_defines("\n".join(path.read_text(encoding="utf-8") for path in HEADERS))


def integer_constants(prefix=""):
    """{name: int} of the header's integer constants whose names start with `prefix`."""
    return {k: v for k, v in header_constants().items() if type(v) is int and k.startswith(prefix)}
