"""A compiled kernel's machine-code entry for fixed argument types: numba without its per-call dispatch.

    substep = entry_point(kn.substep_compliant, *example_args)   # compiles or loads once
    substep(*args)                                               # args of the example's types

Calling a numba dispatcher types every argument first (numba.typeof, then a look-up of the
compiled overload): ~1.4 us for the contact kernel's 17 arguments, as much as half the kernel's
own arithmetic at a sub-step. The simulator calls its kernels with arrays it allocates once and
pybullet's float tuples, whose types never change, so it takes the overload's CPython entry
(`CompileResult.entry_point`, the wrapper numba's dispatcher itself ends in) once per kernel and
argument types. The entry does not type-check: an argument of another dtype or layout would be
misread, so only arguments built for it are passed (`command`'s rates go through
np.ascontiguousarray first). numba's own documentation describes the dispatcher's overloads
(`Dispatcher.overloads`, "Dispatcher objects" in its reference manual).
"""

from __future__ import annotations

from numba import typeof


def entry_point(dispatcher, *example_args):
    """The compiled entry of `dispatcher` for the types of `example_args` (compiled, or loaded
    from numba's cache, on the first call)."""
    signature = tuple(typeof(a) for a in example_args)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point
