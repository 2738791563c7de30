"""Compilation settings of every Numba kernel, in one place.

``FASTMATH`` is off. Measured on Sponza at 1280x720: LLVM fast-math
(``contract, arcp, nsz, reassoc, afn``) made the frame 11% faster, but it moves the raise
test of near-tied samples, so AO differed from the reference by up to 6e-3; exact
agreement with the reference (about 1e-13) is worth more to porters than 11%.
"""

FASTMATH = False

JIT = dict(cache=True, nogil=True, fastmath=FASTMATH)
PARALLEL = dict(cache=True, parallel=True, fastmath=FASTMATH)
