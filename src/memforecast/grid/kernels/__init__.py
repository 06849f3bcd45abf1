"""numba kernels of the grid lookup: intrinsic interpolation and angle contraction.

Plain floats and arrays only (units are handled by :mod:`memforecast.grid.interp`).
Compiled once and cached on disk (``cache=True``; how: :mod:`memforecast.grid.jit`).  The two
stages run on all threads numba is allowed (``NUMBA_NUM_THREADS``, :func:`memforecast.grid.set_threads`);
every event and every draw is computed by one thread in a fixed order, so the
results do not depend on the number of threads.

The kernels, one module per job (docs/grid.md §6-§7), all re-exported here (``__all__``), so
that ``kernels.prepare_events`` and the rest keep their names:

* :mod:`~memforecast.grid.kernels.intrinsic`: stage 1, each event's Gram matrices
  (:func:`prepare_events`, in the order of :func:`cell_order`; :func:`grid_status`);
* :mod:`~memforecast.grid.kernels.blocks`: the per-draw steps of stage 2 (geometry, sky lookup,
  mode factors, coefficient vectors) and :data:`DRAW_BLOCK`;
* :mod:`~memforecast.grid.kernels.contraction`: stage 2, the draws of prepared events
  (:func:`evaluate_draws`, :func:`hermitian_forms`, :func:`draw_order`, :func:`draw_blocks`);
* :mod:`~memforecast.grid.kernels.oneshot`: both stages for one draw per event in one pass
  (:func:`snr_events`).

numba's cache keys each kernel on its own file: after editing a kernel that others call
(from another of these modules, or :mod:`~memforecast.grid.layout`, :mod:`~memforecast.grid.jit`),
delete the callers' cached files (``__pycache__/*.nbi``, ``*.nbc``), or they keep the old code.

The lookup tables travel as two named tuples, :class:`IntrinsicTables` (stage 1)
and :class:`ExtrinsicTables` (stage 2, with one :class:`GroupTables` per channel
group: A/E and T run through the same code).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .blocks import (DRAW_BLOCK, _atan2, _block_coefficients, _block_geometry, _block_mode_factors, _block_sky,
                     _outside, _sincos, _wrap, sky_cell)
from .contraction import (AE_COLUMNS, T_COLUMNS, _contract_group, draw_blocks, draw_order, evaluate_draws,
                          hermitian_forms)
from .intrinsic import (GROUP, _add_rows, _add_rows_shared, _cubic_weights, _locate, _prepare_range, _status,
                        cell_order, grid_status, prepare_events)
from .oneshot import _contract_group_per_draw, _transpose_rows, hermitian_forms_per_draw, snr_events

#: Re-exported from the modules above (the private kernels too, for the tests and the benchmark).
__all__ = [
    "IntrinsicTables", "GroupTables", "ExtrinsicTables",
    "DRAW_BLOCK", "AE_COLUMNS", "T_COLUMNS",
    "GROUP", "grid_status", "prepare_events", "cell_order", "_add_rows", "_add_rows_shared", "_locate",
    "_cubic_weights", "_status", "_prepare_range",
    "sky_cell", "_sincos", "_atan2", "_wrap", "_block_geometry", "_block_sky", "_block_mode_factors",
    "_block_coefficients", "_outside",
    "hermitian_forms", "draw_order", "draw_blocks", "evaluate_draws", "_contract_group",
    "hermitian_forms_per_draw", "snr_events", "_transpose_rows", "_contract_group_per_draw",
]


class IntrinsicTables(NamedTuple):
    """What stage 1 reads: the axes' interpolation coordinates and the packed tables.

    ``table_ae``, ``table_t`` have shape (n_q, n_c1, n_c2, n_mass, P) (packed, normalised
    Gram matrices), ``log_norm`` (n_q, n_c1, n_c2, n_mass, n_modes); ``pair_*[k]`` is
    the mode pair (a, b) of packed entry k; ``cubic_norm[j]`` is 1 where mode j's log power
    is interpolated cubically along every axis (see :func:`prepare_events`), 0 where only in mass.
    """

    ax_mass: np.ndarray
    ax_q: np.ndarray
    ax_c1: np.ndarray
    ax_c2: np.ndarray
    table_ae: np.ndarray
    table_t: np.ndarray
    log_norm: np.ndarray
    pair_ae: np.ndarray
    pair_t: np.ndarray
    cubic_norm: np.ndarray


class GroupTables(NamedTuple):
    """One channel group's slots and where its sky coefficients sit in the flattened sky table.

    Slot ``s`` is mode ``slot_mode[s]`` times sky basis function ``slot_rank[s]``; the
    coefficient of (channel c, pattern p, rank r) is at ``sky_offset + (2 c + p) rank + r``.
    Slots from ``memory_start`` on are the memory's.
    """

    slot_mode: np.ndarray
    slot_rank: np.ndarray
    sky_offset: int
    rank: int
    n_channels: int
    memory_start: int


class ExtrinsicTables(NamedTuple):
    """What stage 2 reads: harmonics over inclination, the sky table, the constellation's rotation."""

    mode_m: np.ndarray
    iota_axis: np.ndarray
    harm_p: np.ndarray
    harm_x: np.ndarray
    sky_re: np.ndarray
    sky_im: np.ndarray
    sky_rows: np.ndarray
    dlon: float
    lat0: float
    dlat: float
    rot_times: np.ndarray
    rotations: np.ndarray
    period: float
    ae: GroupTables
    t: GroupTables
