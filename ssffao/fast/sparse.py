"""Baseline in Numba: sparse point sampling (see :mod:`ssffao.reference.sparse`). Its far
field is :func:`ssffao.fast.mipmap.point_far_march` reading the sheet (``mip=False``)."""

from .mipmap import point_far_march  # noqa: F401

__all__ = ["point_far_march"]
