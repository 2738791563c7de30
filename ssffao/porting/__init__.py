"""Tools for porters: golden vectors of every stage (:mod:`ssffao.porting.golden`).

The specification a port is written from is ``docs/ALGORITHM.md``; the property kit a
port's tests run is :mod:`ssffao.testing`.
"""
