"""The fast path: every sampling stage of :mod:`ssffao.reference` in Numba, one ``prange``
iteration per sweep line (proxy) and per block of receivers (sampling), with the same
results to a stated tolerance (docs/ALGORITHM.md, "Reference and fast, one to one").

What the fast path takes from the reference on purpose, because it is per-frame or
per-direction setup computed once in NumPy, or a record type both paths return (so that
the two can never disagree about it):

================================  ===========================================================
from ``ssffao.reference``         used here for
================================  ===========================================================
``slices.directions``,            the half-directions and their senses; the in-plane axis of
``slices.orientation_of``,        an orientation (``constants.direction_constants``,
``slices.t_axis``                 ``constants.orientation_constants``)
``dense.march_samples``,          the near field's sample distances and their grid stencil,
``dense.march_stencil``           tabled once per direction (``constants.direction_constants``)
``proxy.sweep_grid``,             the sweep grid of an orientation and the LOD level count;
``proxy.n_levels``, ``Proxy``,    the reference's proxy layout, which ``fast.proxy.build_proxy``
``ProxyLevel``, ``SweepGrid``     fills for comparisons
``mipmap.depth_pyramid``,         the mipmap baseline's depth pyramid (built in NumPy)
``mipmap.mip_level``
``receivers.Receivers``,          the receivers' record; normals reconstructed from depth
``receivers.receivers``
``slices.bent_normal``            the bent normal from the summed moments (once per frame)
``combine.ObscuranceResult``      the result record both paths return
``slices.PREV_*``                 the previous sample's kinds, defined beside the reference's
                                  horizon model (the tolerances, ``CLIP_EPS`` ..., come from
                                  :mod:`ssffao.constants`, as the reference's do)
================================  ===========================================================

Everything a kernel runs per receiver, per sample or per sweep-line step is this
package's own code.
"""
