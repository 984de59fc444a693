"""Two float64 lanes in one SIMD register, for kernels that step two independent legs at once.

A :data:`Pair` holds the same quantity for two legs (lane 0 right, lane 1 left). Arithmetic, unary
minus, ``math.sqrt``, ``min`` and ``max`` act lane by lane and mix freely with plain floats (a float
stands for the same value in both lanes), so the models' inline kernels, which are pure arithmetic,
run unchanged on pairs: one instruction steps both legs. numba has no vector type of its own and its
auto-vectoriser does not pair up two legs' scalar chains, so this module gives it one: an LLVM
``<2 x double>`` with the same fast-math flags as the kernels (multiply-adds may fuse, a division may
become a multiplication by a reciprocal).

Semantics lane by lane are those of the scalar code: ``min(a, b)`` is ``b if b < a else a`` and
``max(a, b)`` is ``b if b > a else a`` (Python's choice of operand, NaN included).
"""

from __future__ import annotations

import math
import operator

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, models, overload, register_model

_VECTOR = ir.VectorType(ir.DoubleType(), 2)
_FLAGS = ("contract", "arcp")  # as the kernels' fastmath={"contract", "arcp"}


class PairType(types.Type):
    """numba type of two float64 lanes."""

    def __init__(self):
        super().__init__(name="Pair")


Pair = PairType()


@register_model(PairType)
class _PairModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _VECTOR)


def _index(i):
    return ir.Constant(ir.IntType(32), i)


@intrinsic
def pair(typingctx, right, left):
    """The pair (right, left) of two floats."""
    def codegen(context, builder, signature, args):
        v = builder.insert_element(ir.Constant(_VECTOR, ir.Undefined), args[0], _index(0))
        return builder.insert_element(v, args[1], _index(1))
    return Pair(types.float64, types.float64), codegen


@intrinsic
def splat(typingctx, x):
    """The pair (x, x)."""
    def codegen(context, builder, signature, args):
        v = builder.insert_element(ir.Constant(_VECTOR, ir.Undefined), args[0], _index(0))
        return builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(ir.IntType(32), 2), [0, 0]))
    return Pair(types.float64), codegen


@intrinsic
def lane(typingctx, v, i):
    """Lane ``i`` (0 right, 1 left) of a pair, as a float."""
    if not isinstance(v, PairType):
        return None

    def codegen(context, builder, signature, args):
        return builder.extract_element(args[0], args[1])
    return types.float64(Pair, types.intp), codegen


@intrinsic
def zip_pairs(typingctx, right, left):
    """Two equally long tuples of floats as one tuple of (right, left) pairs."""
    if not (isinstance(right, types.UniTuple) and isinstance(left, types.UniTuple) and right.count == left.count
            and right.dtype == types.float64 and left.dtype == types.float64):
        return None
    result = types.UniTuple(Pair, right.count)

    def codegen(context, builder, signature, args):
        items = []
        for i in range(right.count):
            v = builder.insert_element(ir.Constant(_VECTOR, ir.Undefined), builder.extract_value(args[0], i),
                                       _index(0))
            items.append(builder.insert_element(v, builder.extract_value(args[1], i), _index(1)))
        return context.make_tuple(builder, result, items)
    return result(right, left), codegen


def _binary_intrinsic(instruction):
    @intrinsic
    def op(typingctx, a, b):
        def codegen(context, builder, signature, args):
            return getattr(builder, instruction)(args[0], args[1], flags=_FLAGS)
        return Pair(Pair, Pair), codegen
    return op


def _select_intrinsic(predicate):
    """b where ``b predicate a`` holds, else a (the scalar min/max's choice)."""
    @intrinsic
    def op(typingctx, a, b):
        def codegen(context, builder, signature, args):
            return builder.select(builder.fcmp_ordered(predicate, args[1], args[0]), args[1], args[0])
        return Pair(Pair, Pair), codegen
    return op


@intrinsic
def _sqrt(typingctx, a):
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_VECTOR, [_VECTOR]), "llvm.sqrt.v2f64")
        return builder.call(fn, args)
    return Pair(Pair), codegen


_SCALARS = (types.Float, types.Integer, types.Boolean)


def _overload_binary(function, implementation):
    @overload(function)
    def _binary(a, b):
        if isinstance(a, PairType) and isinstance(b, PairType):
            return lambda a, b: implementation(a, b)
        if isinstance(a, PairType) and isinstance(b, _SCALARS):
            return lambda a, b: implementation(a, splat(b))
        if isinstance(a, _SCALARS) and isinstance(b, PairType):
            return lambda a, b: implementation(splat(a), b)
        return None


_add = _binary_intrinsic("fadd")
_sub = _binary_intrinsic("fsub")
_mul = _binary_intrinsic("fmul")
_div = _binary_intrinsic("fdiv")
for _function, _implementation in ((operator.add, _add), (operator.sub, _sub), (operator.mul, _mul),
                                   (operator.truediv, _div), (min, _select_intrinsic("<")),
                                   (max, _select_intrinsic(">"))):
    _overload_binary(_function, _implementation)


@overload(operator.neg)
def _neg(a):
    if isinstance(a, PairType):
        return lambda a: _sub(splat(-0.0), a)  # -0.0 - x flips the sign of zeros too, as scalar negation
    return None


@overload(math.sqrt)
def _math_sqrt(a):
    if isinstance(a, PairType):
        return lambda a: _sqrt(a)
    return None
