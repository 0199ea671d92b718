"""Numba for the filters' small matrix kernels, loaded when first called.

``numba.njit(cache=True)`` compiles a plain-loop kernel (the Joseph update of a scalar
measurement on a 7x7 covariance, its symmetrisation and floor) to machine code: numpy's
calls on such tiny arrays cost a microsecond or more each in dispatch and temporaries, the
compiled loop a fraction of that: the Joseph update with the symmetrisation 29 -> 8 us, the
adaptive filter's step 43 -> 30 us side by side (``bench.speed``). The price is paid once per
process: importing numba (~0.7 s) and loading the compiled code from its cache (~1 s; a
first compile, cache empty, ~3.5 s), when the first filter is made
(``kernel.warm_up_kernels``), not at import, so the command line's ``--help`` and the modules
that never make a filter do not pay it. Without numba (it is a declared dependency, so only in a broken
install) the same source runs as plain Python: the same results, slower, and said once on
stderr.
"""
from __future__ import annotations

import sys

__all__ = ["lazy_njit"]


class lazy_njit:   # noqa: N801 (used as a decorator)
    """``numba.njit(cache=True)(fn)``, compiled (or loaded from the cache) at the first call;
    the plain function when numba cannot be imported."""

    def __init__(self, fn):
        self.py_func = fn
        self.__doc__, self.__name__ = fn.__doc__, fn.__name__
        self._f = None

    def _compile(self):
        try:
            import numba
        except ImportError as exc:     # a broken install: correct, slower, said
            print(f"uav_prop: numba not importable ({exc}): the filter kernels run as plain "
                  "Python (slower)", file=sys.stderr)
            self._f = self.py_func
        else:
            self._f = numba.njit(cache=True)(self.py_func)
        return self._f

    def __call__(self, *args):
        return (self._f or self._compile())(*args)
