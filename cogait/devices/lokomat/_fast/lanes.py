"""Two or four float64 lanes in one SIMD register, for the fused kernel that steps both legs' joints at once.

A :data:`Pair` holds one quantity for two legs (lane 0 right, lane 1 left); a :data:`Quad` holds it
for both legs' hip and knee (lanes right hip, left hip, right knee, left knee: the low half is the
hips' pair, the high half the knees'). Arithmetic, unary minus, ``math.sqrt``, ``min`` and ``max`` act
lane by lane and mix freely with plain floats (a float stands for the same value in every lane), so
the models' inline kernels, which are pure arithmetic, run unchanged on lanes: one instruction steps
two or four joints. numba has no vector type of its own and its auto-vectoriser does not pair up
independent scalar chains, so this module gives it one: an LLVM ``<2 x double>`` or ``<4 x double>``
with the same fast-math flags as the kernels (multiply-adds may fuse, a division may become a
multiplication by a reciprocal).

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

_FLAGS = ("contract", "arcp")  # as the kernels' fastmath={"contract", "arcp"}


class LanesType(types.Type):
    """numba type of ``width`` float64 lanes."""

    def __init__(self, width: int):
        self.width = width
        super().__init__(name=f"Lanes{width}")


Pair = LanesType(2)
Quad = LanesType(4)


def _vector(width: int) -> ir.VectorType:
    return ir.VectorType(ir.DoubleType(), width)


@register_model(LanesType)
class _LanesModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _vector(fe_type.width))


def _index(i):
    return ir.Constant(ir.IntType(32), i)


def _mask(indices):
    return ir.Constant(ir.VectorType(ir.IntType(32), len(indices)), list(indices))


def _build(builder, width, values):
    v = ir.Constant(_vector(width), ir.Undefined)
    for i, x in enumerate(values):
        v = builder.insert_element(v, x, _index(i))
    return v


def _broadcast(builder, width, x):
    v = builder.insert_element(ir.Constant(_vector(width), ir.Undefined), x, _index(0))
    return builder.shuffle_vector(v, v, _mask([0] * width))


@intrinsic
def pair(typingctx, right, left):
    """The pair (right, left) of two floats."""
    def codegen(context, builder, signature, args):
        return _build(builder, 2, args)
    return Pair(types.float64, types.float64), codegen


@intrinsic
def quad(typingctx, right_hip, left_hip, right_knee, left_knee):
    """The quad (right hip, left hip, right knee, left knee) of four floats."""
    def codegen(context, builder, signature, args):
        return _build(builder, 4, args)
    return Quad(types.float64, types.float64, types.float64, types.float64), codegen


@intrinsic
def splat(typingctx, x):
    """The pair (x, x)."""
    def codegen(context, builder, signature, args):
        return _broadcast(builder, 2, args[0])
    return Pair(types.float64), codegen


@intrinsic
def splat_quad(typingctx, x):
    """The quad (x, x, x, x)."""
    def codegen(context, builder, signature, args):
        return _broadcast(builder, 4, args[0])
    return Quad(types.float64), codegen


@intrinsic
def lane(typingctx, v, i):
    """Lane ``i`` of a pair or quad, as a float."""
    if not isinstance(v, LanesType):
        return None

    def codegen(context, builder, signature, args):
        return builder.extract_element(args[0], args[1])
    return types.float64(v, types.intp), codegen


@intrinsic
def halves(typingctx, v):
    """A quad's (hips, knees): its low and high pairs."""
    if v != Quad:
        return None

    def codegen(context, builder, signature, args):
        lo = builder.shuffle_vector(args[0], args[0], _mask([0, 1]))
        hi = builder.shuffle_vector(args[0], args[0], _mask([2, 3]))
        return context.make_tuple(builder, signature.return_type, [lo, hi])
    return types.UniTuple(Pair, 2)(Quad), codegen


@intrinsic
def join(typingctx, hips, knees):
    """The quad whose low pair is ``hips`` and high pair ``knees``."""
    if hips != Pair or knees != Pair:
        return None

    def codegen(context, builder, signature, args):
        return builder.shuffle_vector(args[0], args[1], _mask([0, 1, 2, 3]))
    return Quad(Pair, Pair), codegen


@intrinsic
def swap_halves(typingctx, v):
    """A quad with its pairs exchanged: (knees, hips) for (hips, knees)."""
    if v != Quad:
        return None

    def codegen(context, builder, signature, args):
        return builder.shuffle_vector(args[0], args[0], _mask([2, 3, 0, 1]))
    return Quad(Quad), codegen


def _float_tuple(t, count=None):
    return (isinstance(t, types.UniTuple) and t.dtype == types.float64
            and (count is None or t.count == count))


@intrinsic
def zip_pairs(typingctx, right, left):
    """Two equally long tuples of floats as one tuple of (right, left) pairs."""
    if not (_float_tuple(right) and _float_tuple(left, right.count)):
        return None
    result = types.UniTuple(Pair, right.count)

    def codegen(context, builder, signature, args):
        items = [_build(builder, 2, [builder.extract_value(args[0], i), builder.extract_value(args[1], i)])
                 for i in range(right.count)]
        return context.make_tuple(builder, result, items)
    return result(right, left), codegen


@intrinsic
def zip_joints(typingctx, hip, knee):
    """A hip's and a knee's equally long tuples of parameters as one tuple of quads (hip, hip, knee, knee):
    the same parameters for both legs' joints."""
    if not (_float_tuple(hip) and _float_tuple(knee, hip.count)):
        return None
    result = types.UniTuple(Quad, hip.count)

    def codegen(context, builder, signature, args):
        items = []
        for i in range(hip.count):
            h = builder.extract_value(args[0], i)
            k = builder.extract_value(args[1], i)
            items.append(_build(builder, 4, [h, h, k, k]))
        return context.make_tuple(builder, result, items)
    return result(hip, knee), codegen


@intrinsic
def load_quad(typingctx, array, i, j):
    """``array[i, j, 0:4]`` of a C-contiguous float64 array of shape (., ., 4) as one quad, in one load.

    No bounds check: the caller checks the array's shape once, outside its loop."""
    if not (isinstance(array, types.Array) and array.ndim == 3 and array.dtype == types.float64
            and array.layout == "C"):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        zero = ir.Constant(ir.IntType(64), 0)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [args[1], args[2], zero])
        return builder.load(builder.bitcast(ptr, _vector(4).as_pointer()), align=8)
    return Quad(array, types.intp, types.intp), codegen


@intrinsic
def store_quad3(typingctx, array, i, j, v):
    """``array[i, j, 0:4] = v`` for a C-contiguous float64 array of shape (., ., 4), in one store.

    No bounds check: the caller checks the array's shape once, outside its loop."""
    if not (isinstance(array, types.Array) and array.ndim == 3 and array.dtype == types.float64
            and array.layout == "C" and v == Quad):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        zero = ir.Constant(ir.IntType(64), 0)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [args[1], args[2], zero])
        builder.store(args[3], builder.bitcast(ptr, _vector(4).as_pointer()), align=8)
        return context.get_dummy_value()
    return types.none(array, types.intp, types.intp, Quad), codegen


def _binary_intrinsic(instruction):
    @intrinsic
    def op(typingctx, a, b):
        def codegen(context, builder, signature, args):
            return getattr(builder, instruction)(args[0], args[1], flags=_FLAGS)
        return a(a, b), codegen
    return op


def _select_intrinsic(predicate):
    """b where ``b predicate a`` holds, else a (the scalar min/max's choice)."""
    @intrinsic
    def op(typingctx, a, b):
        def codegen(context, builder, signature, args):
            return builder.select(builder.fcmp_ordered(predicate, args[1], args[0]), args[1], args[0])
        return a(a, b), codegen
    return op


@intrinsic
def _broadcast_as(typingctx, x, like):
    """x in every lane of a vector as wide as ``like``."""
    def codegen(context, builder, signature, args):
        return _broadcast(builder, like.width, context.cast(builder, args[0], x, types.float64))
    return like(x, like), codegen


@intrinsic
def _sqrt(typingctx, a):
    def codegen(context, builder, signature, args):
        vector = _vector(a.width)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vector, [vector]),
                                            f"llvm.sqrt.v{a.width}f64")
        return builder.call(fn, args)
    return a(a), codegen


_SCALARS = (types.Float, types.Integer, types.Boolean)


def _overload_binary(function, implementation):
    @overload(function)
    def _binary(a, b):
        if isinstance(a, LanesType) and isinstance(b, LanesType) and a.width == b.width:
            return lambda a, b: implementation(a, b)
        if isinstance(a, LanesType) and isinstance(b, _SCALARS):
            return lambda a, b: implementation(a, _broadcast_as(b, a))
        if isinstance(a, _SCALARS) and isinstance(b, LanesType):
            return lambda a, b: implementation(_broadcast_as(a, b), b)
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
    if isinstance(a, LanesType):
        return lambda a: _sub(_broadcast_as(-0.0, a), a)  # -0.0 - x flips the sign of zeros, as scalar negation
    return None


@overload(math.sqrt)
def _math_sqrt(a):
    if isinstance(a, LanesType):
        return lambda a: _sqrt(a)
    return None
