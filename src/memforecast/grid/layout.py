"""The slot layout of a grid's Gram tables: which mode and basis rank each row is.

A channel group's Gram matrix runs over *slots* ``(mode, n)``: mode ``j`` of
the grid (the oscillatory m > 0 modes, then the memory) times the sky basis
function ``n < rank(j)``.  The dominant (2,2) mode and the memory get the
group's full rank, the higher modes a lower one (their share of the SNR is
small; docs/grid.md §4).  Matrices are Hermitian and stored as the upper
triangle, row by row, real parts then imaginary parts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

MEMORY = (2, 0)


@dataclass(frozen=True)
class GroupLayout:
    """Slots of one channel group.

    Attributes
    ----------
    modes : tuple of (l, m)
        Grid modes, memory last as (2, 0).
    ranks : tuple of int
        Sky-basis rank of each mode.
    """

    modes: tuple
    ranks: tuple

    @property
    def slot_mode(self):
        """Index into ``modes`` of every slot."""
        return np.repeat(np.arange(len(self.modes)), self.ranks)

    @property
    def slot_rank(self):
        """Basis index ``n`` of every slot."""
        return np.concatenate([np.arange(r) for r in self.ranks])

    @property
    def size(self):
        """Number of slots ``D``."""
        return int(sum(self.ranks))

    @property
    def packed_size(self):
        """Floats per packed Hermitian matrix: ``D (D + 1)`` (real + imaginary upper triangle)."""
        d = self.size
        return d * (d + 1)

    @property
    def memory_slots(self):
        """Slice of the memory's slots (they are the last ones)."""
        return slice(self.size - self.ranks[-1], self.size)


def make_layout(modes, ranks_22, ranks_memory, ranks_higher, per_mode=None):
    """Group layout: rank ``ranks_22`` for (2,2), ``ranks_memory`` for the memory,
    ``per_mode["lm"]`` for a mode named there (e.g. ``{"21": 2}``), ``ranks_higher`` otherwise."""
    per_mode = per_mode or {}
    osc = tuple(tuple(lm) for lm in modes)
    ranks = tuple(ranks_22 if lm == (2, 2) else int(per_mode.get(f"{lm[0]}{lm[1]}", ranks_higher)) for lm in osc)
    return GroupLayout(osc + (MEMORY,), ranks + (ranks_memory,))


def normalising_modes(modes):
    """Index of the mode whose power normalises each mode's slots (docs/grid.md §5).

    Even-m modes and the memory are normalised by their own power.  The odd-m modes by the
    (2,2) mode's: their amplitudes pass through zero (at q = 1 with equal spins, and where the
    (2,1) spin term cancels ``delta``, Eq. S1 of :mod:`memforecast.physics.waveforms.segment`), where their
    own log power has no smooth extension while their entries over the (2,2) power go smoothly
    through zero (linearly in the amplitude, quadratically on the diagonal).

    Parameters
    ----------
    modes : tuple of (l, m)
        A group's modes, memory last as (2, 0); must hold (2, 2).

    Returns
    -------
    ndarray of int64
    """
    modes = [tuple(lm) for lm in modes]
    i22 = modes.index((2, 2))
    return np.array([i22 if m % 2 else j for j, (_, m) in enumerate(modes)], dtype=np.int64)


def pack_hermitian(matrix):
    """Upper triangle of a Hermitian matrix: real parts then imaginary parts."""
    rows, cols = np.triu_indices(matrix.shape[-1])
    upper = matrix[..., rows, cols]
    return np.concatenate([upper.real, upper.imag], axis=-1)


def unpack_hermitian(packed, size):
    """Inverse of :func:`pack_hermitian`."""
    rows, cols = np.triu_indices(size)
    n = rows.size
    upper = packed[..., :n] + 1j * packed[..., n:]
    out = np.zeros(packed.shape[:-1] + (size, size), dtype=complex)
    out[..., rows, cols] = upper
    out[..., cols, rows] = np.conj(upper)
    return out


@numba.njit(cache=True)
def packed_row_start(i, size):
    """Index of ``Q[i, i]`` in a packed upper triangle (row ``i`` then runs ``Q[i, i:]``)."""
    return i * size - (i * (i - 1)) // 2


@numba.njit(cache=True)
def packed_index(i, j, size):
    """Index of ``Q[i, j]``, ``i <= j``, in a packed upper triangle (the order of :func:`pack_hermitian`)."""
    return packed_row_start(i, size) + (j - i)
