"""Compilation settings of every Numba kernel, in one place.

* ``fastmath`` is off: LLVM's fast-math flags (contraction into fused multiply-adds,
  reassociation, approximate reciprocals) change the rounding of the quantities that
  decisions are made on -- which sample of a bin is the highest, where a sector window
  stops shrinking -- and a different decision is a different answer, not a rounding
  error. ``docs/performance.md`` records what the flags were measured to buy.
* ``error_model="numpy"``: a division by zero gives ``inf`` or ``nan`` as in NumPy (and in
  the reference) instead of raising, and the divisions need no zero test. The kernels
  are written so that such values cannot reach a result (``docs/stability.md``).
* ``cache=True``: compiled kernels are kept on disk (see :mod:`ssffao._jitcache`).
* Two ways to inline, both putting the function's body at every call site, so the
  machine code is of the same kind; they differ in what the first run compiles
  (docs/performance.md, "Cold compile"). ``INLINE`` helpers are inlined by LLVM
  (``forceinline``: the compiled helper is marked ``alwaysinline``), each compiled once
  per signature. ``IR_INLINE`` functions are merged into their callers by Numba
  (``inline="always"``), which copies their intermediate representation -- with every
  helper merged into them -- at each call site: that costs nothing to compile
  separately, but grows with the product of size and call sites (docs/performance.md,
  "Cold compile", measured it when the nested helpers of the raise integral were merged
  this way). So ``IR_INLINE`` is for small leaves and for a march body with a single
  caller, whose helpers are ``INLINE`` or ``JIT`` calls.
"""

FASTMATH = False

JIT = dict(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
PARALLEL = dict(JIT, parallel=True)
INLINE = dict(JIT, forceinline=True)
IR_INLINE = dict(JIT, inline="always")
