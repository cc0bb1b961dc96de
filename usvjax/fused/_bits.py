"""Bit casts between float64 and int64 for the generated kernels (llvmlite ``bitcast``: the
same 64 bits read as the other type, as ``lax.bitcast_convert_type`` does)."""

from __future__ import annotations

from numba.core import types
from numba.extending import intrinsic


@intrinsic
def i64_as_f64(typingctx, x):
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return sig, codegen


@intrinsic
def f64_as_i64(typingctx, x):
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return sig, codegen
