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
"""

FASTMATH = False

JIT = dict(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
PARALLEL = dict(JIT, parallel=True)
INLINE = dict(JIT, inline="always")
