"""Calling compiled kernels cheaply: machine-code entries without numba's dispatch, and records.

    substep = entry_point(kn.substep, *example_args)   # compiles or loads once
    substep(*args)                                     # args of the example's types

    rec = record([("prm", np.float64, (24,)), ("flags", np.uint8, (16, 2)),
                  ("pen", np.float64, ())])
    prm = field(rec, "prm")                            # a view: writes reach the kernel's record

Calling a numba dispatcher types every argument first (numba.typeof, then a look-up of the
compiled overload): ~1.4 us for the contact kernel's 17 arguments, as much as half the kernel's
own arithmetic at a sub-step. The simulator calls its kernels with arrays it allocates once and
pybullet's float tuples, whose types never change, so it takes the overload's CPython entry
(`CompileResult.entry_point`, the wrapper numba's dispatcher itself ends in) once per kernel and
argument types. The entry does not type-check: an argument of another dtype or layout would be
misread, so only arguments built for it are passed (`command`'s rates go through
np.ascontiguousarray first). numba's own documentation describes the dispatcher's overloads
(`Dispatcher.overloads`, "Dispatcher objects" in its reference manual).

Even through the entry, each array argument costs ~30 ns to unpack (measured: ten
arrays 330 ns, one 45 ns), which for the tick's kernels was about a fifth of the tick. A
`record` holds a kernel's constants and state, each array a field, in one numpy structured
array of one element: the kernel takes it as one argument and, in nopython code, `r = rec[0]`
gives every field as an array (or scalar) over the record's own memory (numba's "Record"
arrays with nested array fields, its documentation's "Supported NumPy features"). Python keeps
`field` views of the same memory, so both sides read and write the one state. numba's records
take no bool fields: flags are uint8 0 / 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import typeof


def entry_point(dispatcher, *example_args):
    """The compiled entry of `dispatcher` for the types of `example_args` (compiled, or loaded
    from numba's cache, on the first call)."""
    signature = tuple(typeof(a) for a in example_args)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point


def record(fields: Sequence[tuple[str, type, tuple[int, ...]]]) -> np.ndarray:
    """A zeroed record of `fields` (name, numpy scalar type, shape; () for a scalar), aligned:
    a structured array of one element, which a kernel takes as one argument."""
    return np.zeros(
        1, dtype=np.dtype([(name, dtype, shape) for name, dtype, shape in fields], align=True)
    )


def field(rec: np.ndarray, name: str) -> np.ndarray:
    """The view of `rec`'s array field `name` (C-contiguous, its declared shape); for a scalar
    field, its 1-element view (read `v[0]`, write `v[0] = x`)."""
    view = rec[name]
    return view[0] if view.ndim > 1 else view


class RecordScalar:
    """A property over a scalar field of its owner's record (`owner.record`): a read converts the
    field (`convert`: float, int), a write stores into it.

        class Legs:
            max_penetration_m = RecordScalar("pen", float, "The deepest sole corner this tick (m).")
    """

    def __init__(self, name: str, convert: type, doc: str):
        self.name, self.convert, self.__doc__ = name, convert, doc

    def __get__(self, owner, owner_type=None):
        if owner is None:
            return self
        return self.convert(owner.record[self.name][0])

    def __set__(self, owner, value) -> None:
        owner.record[self.name][0] = value
