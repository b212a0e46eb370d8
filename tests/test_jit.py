"""transpressor._jit.njit: a kernel called from kernels compiles once, for non-literal types."""

import numba
import numpy as np
from numba.core import types

from transpressor._jit import _Kernel, njit


def _callee_and_caller(jit):
    @jit
    def add_one(x, count):
        x[count] = count
        return count + 1

    @jit
    def fill(n):
        x = np.zeros(n)
        count = 0  # a literal 0 first, an int64 after the loop's back edge
        for _ in range(n):
            count = add_one(x, count)
        return x, count

    return add_one, fill


def test_callee_is_compiled_once_for_non_literal_types():
    add_one, fill = _callee_and_caller(njit)
    x, count = fill(5)
    assert count == 5 and np.array_equal(x, np.arange(5.0))
    assert isinstance(add_one, _Kernel) and len(add_one.signatures) == 1
    assert not any(isinstance(t, types.Literal) for t in add_one.signatures[0])


def test_plain_numba_compiles_the_literal_copy_too():
    # The behaviour njit avoids: numba's own dispatcher compiles add_one for Literal[int](0) and int64.
    add_one, fill = _callee_and_caller(numba.njit)
    assert fill(5)[1] == 5
    assert len(add_one.signatures) == 2 and any(isinstance(t, types.Literal) for sig in add_one.signatures for t in sig)


def test_decorator_forms():
    @njit
    def bare(x):
        return x + 1.0

    @njit("float64(float64)")
    def typed(x):
        return 2.0 * x

    @njit(cache=False, inline="always")
    def inlined(x):
        return x - 1.0

    @njit
    def uses(x):
        return inlined(x)

    assert bare(1.0) == 2.0 and typed(3.0) == 6.0 and uses(1.0) == 0.0
    assert [str(s) for s in typed.signatures] == ["(float64,)"] and isinstance(typed, _Kernel)
