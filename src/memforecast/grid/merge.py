"""The last step of a grid build: finished parts merged into the grid file, with its tables and metadata.

Each chunk of a build (:mod:`memforecast.grid.build`) is a Parquet part in ``<out>.parts/``
(``_part_path()``); :func:`merge_parts` reads them, sorts the rows by node then mass, and
writes them through :func:`memforecast.grid.schema.write_grid` with the auxiliary tables (sky
grid, rotations, segment bounds, sky factorisation) and the metadata (provenance, waveform,
noise, axes, layout; docs/grid.md §8, §9).  Re-exported by :mod:`memforecast.grid.build`.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np

from .. import __version__
from ..runtime.provenance import platform_fingerprint
from . import schema
from .layout import normalising_modes
from .sky import GROUPS
from ..physics.waveforms import model_version


def _part_path(parts_dir, index):
    return os.path.join(parts_dir, f"part-{index:05d}.parquet")


def _git_commit():
    try:
        here = os.path.dirname(os.path.abspath(__file__))
        out = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except Exception:
        return "unknown"


def merge_parts(config, out, parts_dir, n_chunks, factorization, layouts):
    """Merge finished parts into the grid file (sorted by node, then mass; docs/grid.md §8, §9)."""
    instrument = config.instrument()
    axes = config.axes()
    columns, segment_bounds, platforms, terms_used = _read_parts(parts_dir, n_chunks, axes)
    aux = _aux_tables(factorization, layouts, segment_bounds, parts_dir)
    meta = _grid_metadata(config, layouts, instrument, axes, factorization, platforms, terms_used)
    checksum = schema.write_grid(out, columns, aux, meta)
    meta["data_checksum"] = checksum
    return meta


def _read_parts(parts_dir, n_chunks, axes):
    """The parts' rows, sorted by node then mass (docs/grid.md §8), the nodes' segments and the platforms.

    The segment bounds ``[t_start, t_end]`` [M] of each node come from the parts' metadata
    (NaN where none gave them); the platforms are this process's first (it built the sky
    tables), then those of the chunks.
    """
    import pyarrow.parquet as pq

    tables = []
    terms_used = None
    _, q_axis, c1_axis, c2_axis = axes
    segment_bounds = np.full((q_axis.size, c1_axis.size, c2_axis.size, 2), np.nan)
    platforms = [platform_fingerprint()]
    for i in range(n_chunks):
        path = _part_path(parts_dir, i)
        table = pq.read_table(path)
        part = json.loads(table.schema.metadata[b"memforecast.part"])
        terms_used = part["terms_used"]
        for iq, i1, i2, t_start, t_end in part.get("segments", []):
            segment_bounds[iq, i1, i2] = (t_start, t_end)
        if part.get("platform", platforms[0]) not in platforms:
            platforms.append(part["platform"])
        tables.append(schema.from_arrow(table))
    columns = {name: np.concatenate([t[name] for t in tables]) for name in schema.DATA_COLUMNS}
    order = np.lexsort((columns["log10_mass"], columns["chi2z"], columns["chi1z"], columns["q"]))
    columns = {name: values[order] for name, values in columns.items()}
    return columns, segment_bounds, platforms, terms_used


def _aux_tables(factorization, layouts, segment_bounds, parts_dir):
    """The file's auxiliary tables: sky grid, rotations, segment bounds, sky factorisation (docs/grid.md §2, §8)."""
    aux = {
        "sky_lon": factorization.lon, "sky_lat": factorization.lat,
        "rotation_times_s": factorization.rotation_times_s, "rotations": factorization.rotations,
        "period_s": np.array([factorization.period_s]),
        "reference_positions_m": factorization.reference_positions_m,
    }
    if np.isnan(segment_bounds).any():
        raise schema.GridFileError(f"the parts in {parts_dir!r} lack the segment bounds of {int(np.isnan(segment_bounds).sum()) // 2} "
                            "nodes (parts written by a memforecast before 2026-12-17): build again without `resume`", parameter="resume")
    aux["segment_bounds_m"] = segment_bounds
    for group in GROUPS:
        rank = max(layouts[group].ranks)
        table = factorization.table[group][..., :rank]
        aux[f"sky_{group}_re"] = table.real.astype(np.float32)
        aux[f"sky_{group}_im"] = table.imag.astype(np.float32)
    return aux


def _grid_metadata(config, layouts, instrument, axes, factorization, platforms, terms_used):
    """The file's metadata: provenance, waveform, noise, axes, layout and representation (docs/grid.md §8)."""
    import lisaorbits

    log_mass, q_axis, c1_axis, c2_axis = axes
    return {
        "package_version": __version__,
        "git_commit": _git_commit(),
        # the build code's revision of the numbers (cached grids of an older one are stale)
        "build_revision": schema.BUILD_REVISION,
        # the CPU instruction set and library versions that computed the numbers (docs/reproducibility.md):
        # the merging process's first, then any other that computed chunks (a Dask cluster, a resumed build)
        "platforms": platforms,
        "waveform": {"model": config.waveform, "version": model_version(config.waveform), "modes": config.modes,
                     "mode_list": [list(m) for m in layouts["AE"].modes[:-1]], "memory_terms": config.memory_terms,
                     "memory_terms_used": terms_used, "dt_M": config.dt},
        "segment": f"{config.n_cycles:g} (2,2) cycles before peak to end of ringdown, Planck taper over one cycle",
        "segment_bounds": ("aux table segment_bounds_m (n_q, n_chi1, n_chi2, 2): first and last sample of each node's "
                           "segment [M] relative to the (2,2) peak; seconds = M * detector-frame mass * G Msun / c^3"),
        "noise": {"model": instrument.describe(), "tdi": config.tdi,
                  "galactic": config.galactic, "observation_years": config.observation_years,
                  **({"galactic_convention": config.galactic_convention} if config.galactic else {}),
                  # the instrument's budget (name, amplitudes, source; a table's path and SHA-256): files
                  # without it were built with the SciRD budget (memforecast.grid.interp.instrument_record)
                  "instrument": instrument.to_dict()},
        "band_hz": [config.f_min_hz, config.f_max_hz],
        # interpolation is the reader's (memforecast.grid.interp), not the file's
        "axes": {
            "log10_mass": {"values": log_mass.tolist(), "unit": "log10(M / Msun), detector-frame total mass"},
            "q": {"values": q_axis.tolist(), "unit": "m1/m2 >= 1"},
            "chi1z": {"values": c1_axis.tolist(), "unit": "dimensionless"},
            "chi2z": {"values": c2_axis.tolist(), "unit": "dimensionless"},
        },
        "layout": {g: {"modes": [list(m) for m in layouts[g].modes], "ranks": list(layouts[g].ranks)}
                   for g in GROUPS},
        # the mode whose power normalises each mode's entries (odd m: the (2,2)); files without it
        # normalise every mode by its own power (memforecast.grid.interp.normalising_modes_of)
        "normalised_by": normalising_modes(layouts["AE"].modes).tolist(),
        "representation": ("SNR^2 = sum_alpha gamma^H Q gamma / d_L^2; Q_ab = sqrt(N_n(a) N_n(b)) unpack(gram)_ab "
                           "at 1 Mpc, N = exp(log_norm) per mode, n(a) = normalised_by[mode of slot a]; "
                           "gamma from the sky tables (rank-R factorisation of T(f, k)), -2Y_lm harmonics and psi; "
                           "positive-frequency mode spectra"),
        "reference_distance_mpc": 1.0,
        "orbits": {"generator": "lisaorbits.EqualArmlengthOrbits() (defaults)", "version": lisaorbits.__version__,
                   "reference_time_s": 0.0, "period_s": factorization.period_s},
        "sky": dict(config.sky),
        # the configuration fixes the content; no timestamps, so rebuilt files compare equal
        "build": {"config": config.to_dict()},
    }
