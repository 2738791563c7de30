"""Read-only buffers of the kernels: ``(address, length)`` and three load intrinsics.

Numba reference-counts every array a compiled function receives -- an atomic
add on entry and a release-ordered atomic subtract on every exit -- and cannot always
remove the pair in branchy code. At one call per receiver-direction (and in the falloff
evaluation, once per quadrature node) that cost more than the arithmetic, and with two
threads the counters of shared arrays bounce between the cores' caches
(docs/performance.md). So the read-only inputs of the sampling and proxy kernels -- the
sheet, the stencils, the running sums, the pyramid, a user falloff's table -- travel as
plain integers: the address of a C-contiguous NumPy array, which the Python driver keeps
alive for the duration of the call, and the kernels read them with :func:`load_f64`,
:func:`load_i64` and :func:`load_u8` at flat indices (row-major). Arrays the kernels
write stay ordinary NumPy arguments of the parallel loop (no per-iteration cost there).

There are no bounds checks, as in the rest of the kernels (Numba's default): every index
is derived from shapes that the driver checked.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["address", "load_f64", "load_i64", "load_u8"]


def address(array: np.ndarray, dtype) -> int:
    """The address of ``array`` (which must already be C-contiguous of ``dtype``, so that
    the caller owns what the kernel reads)."""
    if array.dtype != np.dtype(dtype) or not array.flags.c_contiguous:
        raise TypeError(f"kernel buffers must be C-contiguous {np.dtype(dtype)}, got "
                        f"{array.dtype} (contiguous: {array.flags.c_contiguous})")
    return int(array.ctypes.data)


def _loader(ll_type, nb_type):
    @intrinsic
    def load(typingctx, addr, index):
        sig = nb_type(types.int64, types.int64)

        def codegen(context, builder, signature, args):
            base = builder.inttoptr(args[0], ll_type.as_pointer())
            return builder.load(builder.gep(base, [args[1]], inbounds=True))
        return sig, codegen
    return load


load_f64 = _loader(ir.DoubleType(), types.float64)
load_f64.__doc__ = "``((double *) addr)[index]``"
load_i64 = _loader(ir.IntType(64), types.int64)
load_i64.__doc__ = "``((int64_t *) addr)[index]``"
load_u8 = _loader(ir.IntType(8), types.uint8)
load_u8.__doc__ = "``((uint8_t *) addr)[index]`` (NumPy booleans)"
