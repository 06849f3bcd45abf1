"""How the lookup kernels are compiled: the numba options they share, their vector width, one vector primitive.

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

LLVM's x86 tuning for AVX-512 server cores prefers 256-bit vectors (``prefer-256-bit``: on
the first AVX-512 chips the wide units lowered the clock). On this machine's cores the
kernels' preamble (float64 geometry and mode factors, the float32 sky rows) runs ~10 %
faster with 512-bit vectors; the coefficient step does not, and does not ask for them. ``prefer_wide_vectors()``, called first in a
kernel, gives that one function LLVM's attributes ``"prefer-vector-width"="512"`` and
``"min-legal-vector-width"="512"`` (what ``clang -mprefer-vector-width=512`` sets), and
nothing else in the process changes. Vector width does not change arithmetic here: every
vectorised loop is element-wise (no reductions across lanes), so results are bit for bit
those of 256-bit code. llvmlite only accepts a fixed list of function attributes; these two
are added to its attribute set directly, and where that fails, or numba's target CPU lacks
AVX-512 (the host's features, or ``NUMBA_CPU_FEATURES``), the call does nothing.

Each hook that cannot take effect says why at debug level (logger ``memforecast.grid.jit``);
``tests/test_jit.py`` checks in the compiled LLVM IR and assembly that each one does take
effect with the numba and llvmlite versions that ``pyproject.toml`` allows.

``transpose_tile()`` moves an 8 x 8 float32 tile from rows to columns with vector
shuffles. numba (and LLVM's vectoriser) turn the plain loop ``dst[c, r] = src[r, c]`` into
one scalar load and one scalar store per element; the shuffles do the same move in 8
loads, 24 shuffles and 8 stores. It only moves values, so results are bit for bit those
of the plain loop.
"""

from __future__ import annotations

import contextlib
import logging

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: Side of the tile that ``transpose_tile()`` moves (one 256-bit vector of float32).
TILE = 8


logger = logging.getLogger("memforecast.grid.jit")


def _noalias_option():
    try:
        from numba.core import cpu, options
        from numba.core.compiler import Flags

        if not hasattr(Flags, "noalias"):
            logger.debug("noalias: numba %s's compiler has no Flags.noalias; the kernels compile without it "
                         "(slower, same results)", numba.__version__)
            return {}
        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = options._mapping("noalias")
        return {"noalias": True}
    except (ImportError, AttributeError) as error:  # pragma: no cover - depends on numba's internals
        logger.debug("noalias: cannot register the option with numba %s's CPU target (%s); the kernels compile "
                     "without it (slower, same results)", numba.__version__, error)
        return {}


#: ``{"noalias": True}`` where numba supports it (see the module docstring), else ``{}``.
NOALIAS = _noalias_option()


def _shuffle(builder, first, second, mask):
    """``shufflevector first, second, mask`` (indices 0-7 pick from ``first``, 8-15 from ``second``)."""
    return builder.shuffle_vector(first, second, ir.Constant(ir.VectorType(ir.IntType(32), TILE), mask))


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``llvm.fma``; vectorises), for three floats of one type.

    Where a kernel must give the same bits whatever LLVM's optimiser does around it, it
    writes its fused multiply-adds out with this instead of letting ``fastmath={"contract"}``
    choose which products to fuse (a choice that can differ between two compilations of the
    same code in different callers).
    """
    if not (a == b == c and isinstance(a, types.Float)):
        return None

    def codegen(context, builder, sig, args):
        return builder.fma(*args)

    return a(a, a, a), codegen


@intrinsic
def transpose_tile(typingctx, src, row, col, dst):
    """``dst[col:col + 8, row:row + 8] = src[row:row + 8, col:col + 8].T`` for C-contiguous 2-D float32 arrays.

    The caller keeps the tile inside both arrays (no bounds checks). Three rounds of
    shuffles, as in the classic AVX 8 x 8 transpose: interleave pairs of rows
    (unpacklo/unpackhi), then pairs of those (shufps), then swap 128-bit halves
    (vperm2f128); LLVM picks the instructions.
    """
    fits = (isinstance(src, types.Array) and isinstance(dst, types.Array) and src.ndim == dst.ndim == 2
            and src.dtype == dst.dtype == types.float32 and src.layout == dst.layout == "C" and dst.mutable)
    if not fits:
        return None
    signature = types.void(src, types.intp, types.intp, dst)

    def codegen(context, builder, sig, args):
        source = context.make_array(sig.args[0])(context, builder, args[0])
        target = context.make_array(sig.args[3])(context, builder, args[3])
        r0, c0 = args[1], args[2]
        vector = ir.VectorType(ir.FloatType(), TILE).as_pointer()

        def row_pointer(array, first, offset, along):
            width = cgutils.unpack_tuple(builder, array.shape)[1]
            index = builder.add(builder.mul(builder.add(first, ir.Constant(first.type, offset)), width), along)
            return builder.bitcast(builder.gep(array.data, [index]), vector)

        rows = [builder.load(row_pointer(source, r0, i, c0), align=4) for i in range(TILE)]
        pairs = []  # pairs[2k], pairs[2k + 1]: rows 2k, 2k + 1 interleaved (low and high halves of each lane)
        for i in range(0, TILE, 2):
            pairs.append(_shuffle(builder, rows[i], rows[i + 1], [0, 8, 1, 9, 4, 12, 5, 13]))
            pairs.append(_shuffle(builder, rows[i], rows[i + 1], [2, 10, 3, 11, 6, 14, 7, 15]))
        quads = [None] * TILE  # quads[g + k]: column k (lane 0) and k + 4 (lane 1) of rows g .. g + 3
        for g in (0, 4):
            for k, (a, b) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
                mask = [0, 1, 8, 9, 4, 5, 12, 13] if b == 0 else [2, 3, 10, 11, 6, 7, 14, 15]
                quads[g + k] = _shuffle(builder, pairs[g + a], pairs[g + a + 2], mask)
        for k in range(4):
            low = _shuffle(builder, quads[k], quads[k + 4], [0, 1, 2, 3, 8, 9, 10, 11])
            high = _shuffle(builder, quads[k], quads[k + 4], [4, 5, 6, 7, 12, 13, 14, 15])
            builder.store(low, row_pointer(target, c0, k, r0), align=4)
            builder.store(high, row_pointer(target, c0, k + 4, r0), align=4)
        return context.get_dummy_value()

    return signature, codegen


def target_features():
    """The CPU features numba compiles for: ``NUMBA_CPU_FEATURES`` if set, else the host's (as numba does)."""
    from numba.core import config

    if config.CPU_FEATURES is not None:
        return config.CPU_FEATURES
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_features().flatten()


def _wide_vector_attributes():
    try:
        features = target_features()
    except Exception as error:  # pragma: no cover - depends on the host and llvmlite
        logger.debug("prefer_wide_vectors: cannot read the target's CPU features (%s); it does nothing", error)
        return ()
    if "+avx512f" not in features.split(","):
        logger.debug("prefer_wide_vectors: the target CPU (%s) has no AVX-512; it does nothing",
                     numba.core.config.CPU_NAME or "host")
        return ()
    return ('"prefer-vector-width"="512"', '"min-legal-vector-width"="512"')


#: The function attributes ``prefer_wide_vectors()`` sets (empty where numba's target has no AVX-512).
WIDE_VECTOR_ATTRIBUTES = _wide_vector_attributes()
_logged = set()


@intrinsic
def prefer_wide_vectors(typingctx):
    """Let LLVM vectorise the calling kernel with 512-bit vectors (see the module docstring); no run-time cost."""

    def codegen(context, builder, sig, args):
        try:
            for attribute in WIDE_VECTOR_ATTRIBUTES:
                set.add(builder.function.attributes, attribute)  # past llvmlite's list of known names
        except Exception as error:  # pragma: no cover - an llvmlite whose attributes are not a set
            if "attributes" not in _logged:
                _logged.add("attributes")
                logger.debug("prefer_wide_vectors: llvmlite's function attributes do not take %s (%s); the kernels "
                             "keep LLVM's vector width", WIDE_VECTOR_ATTRIBUTES, error)
        return context.get_dummy_value()

    return types.void(), codegen


@contextlib.contextmanager
def on_first_compile(callback, package="memforecast"):
    """Call ``callback()`` once, when numba first compiles a function of ``package`` inside the block.

    numba announces a compilation (the ``"numba:compile"`` event of ``numba.core.event``) only
    when it compiles: code loaded from its cache, or compiled earlier in the process, raises no
    event. So the callback runs exactly when a run is about to wait for the compiler, whichever
    kernels the run happens to need.
    """
    from numba.core import event

    called = []

    class _FirstCompile(event.Listener):
        def on_start(self, ev):
            dispatcher = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
            if not called and (module == package or module.startswith(package + ".")):
                called.append(True)
                callback()

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", _FirstCompile()):
        yield
