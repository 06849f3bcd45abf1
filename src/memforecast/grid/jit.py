"""How the lookup kernels are compiled: the numba options they share.

``numba.njit`` cannot say that a function's array arguments never overlap, so LLVM
must assume that every store into a scratch array may change every other array. It
then reloads accumulators from memory on each step, and it refuses to vectorise loops
that would need more run-time overlap checks than it allows. numba's compiler has the
flag (``Flags.noalias``: it marks the data pointers of the arguments ``noalias``, as C's
``restrict`` does; parfors uses it for its generated kernels), but the CPU target does
not accept it as a decorator option. :data:`NOALIAS` registers it, so that the kernels
can say ``noalias=True``. If a numba version lacks the flag, :data:`NOALIAS` is empty and
the kernels compile without it: slower, with the same results, because the flag only
lets LLVM keep values in registers and does not reorder any arithmetic.

A kernel compiled with ``**NOALIAS`` promises that, during one call, no array it writes
shares memory with any other array argument. Every caller in this package passes
freshly allocated scratch and output arrays.
"""

from __future__ import annotations


def _noalias_option():
    try:
        from numba.core import cpu, options
        from numba.core.compiler import Flags

        if not hasattr(Flags, "noalias"):
            return {}
        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = options._mapping("noalias")
        return {"noalias": True}
    except (ImportError, AttributeError):  # pragma: no cover - depends on numba's internals
        return {}


#: ``{"noalias": True}`` where numba supports it (see the module docstring), else ``{}``.
NOALIAS = _noalias_option()
