"""Spin directions of a population: the named tilt distributions and the spin vectors of a study (docs/precession.md §2).

A catalogue gives each black hole's spin as its z component (along the orbital angular momentum
``L``), as a magnitude and polar angle, or as a vector (:mod:`memforecast.population.catalogs`).
The forecast flattens every spin to ``chi_z`` (the paper's "simplifying assumption", its Sec. V);
the precession study (:mod:`memforecast.population.precession`) needs the vectors.  A tilt
distribution says where they come from:

==============  ======================================================================================
name            spin of each black hole (magnitude ``a``, polar angle ``theta`` to ``L``, azimuth ``phi``)
==============  ======================================================================================
``aligned``     ``(0, 0, chi_z)``: the catalogue's z spin, nothing in the plane (today's forecast, the
                paper's convention)
``wet``         ``a`` from the catalogue, ``cos theta`` uniform in ``[cos 10°, 1]`` (uniform on the cap
                within :data:`WET_MAX_TILT_DEG` of ``L``), ``phi`` uniform: gas-rich ("wet") mergers, whose
                circumbinary disc aligns both spins with the orbit before the merger to within about
                10° for a cold disc (Bogdanović, Reynolds & Miller 2007, ApJ 661, L147,
                arXiv:astro-ph/0703054; Dotti et al. 2010, MNRAS 402, 682, arXiv:0910.5729: residual
                misalignments below ~10° in a cold and ~30° in a warmer disc)
``isotropic``   ``a`` from the catalogue, ``cos theta`` uniform in ``[-1, 1]``, ``phi`` uniform: gas-poor
                ("dry") mergers, where nothing aligns the spins (Bogdanović et al. 2007; the
                spin models of Barausse 2012, MNRAS 423, 2533, and Berti & Volonteri 2008, ApJ 684, 822)
``catalogue``   the catalogue's own vectors (:mod:`memforecast.population.catalogs.spins`): ``chi1x, y, z``,
                or ``a, thS, phS``; where a file gives ``a, thS`` without an azimuth, ``phi`` uniform
                (the stated assumption); z spins only: as ``aligned``
==============  ======================================================================================

The magnitude ``a`` is the catalogue's spin magnitude where it has one (``a1 a2``, or the norm
of a vector) and ``|chi_z|`` where it gives only z spins (the synthetic presets): a stated
assumption, since their generator's magnitudes are not stored.  The flattened binary of a
tilted spin is ``chi_z = a cos theta``; so a ``wet`` or ``isotropic`` study forecasts its own
flattened population beside the precessing one.

The angles are not drawn into any catalogue file: they come, on demand, from a stream of their
own, ``SeedSequence(seed, spawn_key=(crc32("tilts"), crc32(model name), crc32(tilts), file))``
(:func:`tilt_stream`), four uniforms per event of a file in file order, so a preset's files and
every other random stream stay bit-identical (docs/reproducibility.md).  The in-plane directions
are in the frame of ``L`` at the reference frequency, ``x`` along the line of separation of the two
black holes (LAL's ``L0`` frame, as the precessing waveforms take them).
"""

from __future__ import annotations

import zlib

import numpy as np

from ..errors import InputError

#: Names of the tilt distributions, in the order of the table above.
TILT_DISTRIBUTIONS = ("aligned", "wet", "isotropic", "catalogue")
#: Largest polar angle of a spin to ``L`` [deg] under ``wet`` (Bogdanović et al. 2007; Dotti et al. 2010, cold discs).
WET_MAX_TILT_DEG = 10.0
#: What each distribution is, in words (for tables, figures and messages).
TILT_DESCRIPTIONS = {
    "aligned": "spins along L (the catalogue's chi_z), the paper's convention",
    "wet": f"gas-rich mergers: spins uniform within {WET_MAX_TILT_DEG:g} deg of L, azimuth uniform "
           "(Bogdanovic et al. 2007; Dotti et al. 2010)",
    "isotropic": "gas-poor (dry) mergers: spin directions isotropic (Bogdanovic et al. 2007)",
    "catalogue": "the catalogue's own spin vectors (azimuths uniform where it gives none)",
}


def check_tilts(tilts):
    """The name of a tilt distribution, checked (:data:`TILT_DISTRIBUTIONS`).

    Raises
    ------
    InputError
        For anything else, naming the choices (``parameter="tilts"``).
    """
    if not isinstance(tilts, str) or tilts not in TILT_DISTRIBUTIONS:
        raise InputError(f"`tilts={tilts!r}` is not a tilt distribution; choose one of "
                         f"{', '.join(TILT_DISTRIBUTIONS)} (docs/precession.md §2)", parameter="tilts")
    return tilts


def tilt_stream(seed, model_name, tilts, file_index):
    """The random stream of the spin angles of one file of a model under ``tilts`` (module docstring)."""
    key = (zlib.crc32(b"tilts"), zlib.crc32(str(model_name).encode()), zlib.crc32(tilts.encode()), int(file_index))
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key))


def cos_tilt_from_uniform(u, tilts):
    """``cos theta`` of a spin from a uniform deviate ``u`` in [0, 1) under a tilted distribution.

    ``wet``: uniform in ``[cos 10°, 1]`` (uniform on the spherical cap); ``isotropic``: uniform in
    ``[-1, 1]``.
    """
    u = np.asarray(u, dtype=float)
    if tilts == "wet":
        low = np.cos(np.deg2rad(WET_MAX_TILT_DEG))
        return 1.0 - u * (1.0 - low)
    if tilts == "isotropic":
        return 2.0 * u - 1.0
    raise InputError(f"`tilts={tilts!r}` draws no angles; the tilted distributions are 'wet' and 'isotropic'",
                     parameter="tilts")


def spin_vectors(chi_z, magnitude, tilts, u_cos, u_phi):
    """Spin vectors of one black hole of each event, shape ``(n, 3)``, in the ``L0`` frame (module docstring).

    Parameters
    ----------
    chi_z : ndarray
        The catalogue's z spins (used as they are under ``aligned``).
    magnitude : ndarray
        The spin magnitudes (``|chi_z|`` for a catalogue of z spins).
    tilts : str
        One of :data:`TILT_DISTRIBUTIONS`.
    u_cos, u_phi : ndarray
        Uniform deviates of the polar angle's cosine and of the azimuth (unused under ``aligned``).
    """
    chi_z = np.asarray(chi_z, dtype=float)
    out = np.zeros(chi_z.shape + (3,))
    if check_tilts(tilts) in ("aligned", "catalogue"):  # catalogue: file_spin_vectors gives the file's own
        out[..., 2] = chi_z
        return out
    a = np.asarray(magnitude, dtype=float)
    c = cos_tilt_from_uniform(u_cos, tilts)
    s = np.sqrt(np.clip(1.0 - c * c, 0.0, None))
    phi = 2.0 * np.pi * np.asarray(u_phi, dtype=float)
    out[..., 0], out[..., 1], out[..., 2] = a * s * np.cos(phi), a * s * np.sin(phi), a * c
    return out


def file_spin_vectors(seed, model_name, tilts, file_index, chi1z, chi2z, spins=None):
    """Both spin vectors of every event of one file, ``(chi1, chi2)`` each ``(n, 3)``, drawn from :func:`tilt_stream`.

    ``spins`` is the file's :func:`~memforecast.population.catalogs.spins.in_plane_spins` (``Catalogue.spins``;
    None for z spins): it gives the magnitudes (else ``|chi1z|, |chi2z|``) and, under ``catalogue``, the
    directions.
    """
    from .catalogs.spins import spin_vectors as catalogue_vectors

    chi1z, chi2z = np.asarray(chi1z, dtype=float), np.asarray(chi2z, dtype=float)
    m1, m2 = (np.abs(chi1z), np.abs(chi2z)) if spins is None else (spins["magnitude1"], spins["magnitude2"])
    if check_tilts(tilts) == "aligned":
        return spin_vectors(chi1z, m1, tilts, None, None), spin_vectors(chi2z, m2, tilts, None, None)
    u = tilt_stream(seed, model_name, tilts, file_index).random((4, chi1z.size))
    if tilts == "catalogue":
        return (catalogue_vectors(chi1z, spins, "1", 2.0 * np.pi * u[1]),
                catalogue_vectors(chi2z, spins, "2", 2.0 * np.pi * u[3]))
    return spin_vectors(chi1z, m1, tilts, u[0], u[1]), spin_vectors(chi2z, m2, tilts, u[2], u[3])


def chi_p(q, chi1, chi2):
    """Effective precession spin ``chi_p`` (Schmidt, Ohme & Hannam 2015, PRD 91, 024043, Eq. 3.4; docs/precession.md Eq. P1).

    ``chi_p = max(chi1_perp, q' (4 q' + 3) / (4 + 3 q') chi2_perp)`` with ``q' = m2 / m1 = 1 / q <= 1``
    and ``chi_perp`` the in-plane magnitude of each spin.

    Parameters
    ----------
    q : ndarray
        Mass ratio ``m1 / m2 >= 1``.
    chi1, chi2 : ndarray, shape (n, 3)
    """
    small = 1.0 / np.asarray(q, dtype=float)
    perp1 = np.hypot(chi1[..., 0], chi1[..., 1])
    perp2 = np.hypot(chi2[..., 0], chi2[..., 1])
    return np.maximum(perp1, small * (4.0 * small + 3.0) / (4.0 + 3.0 * small) * perp2)


def tilt_angles(chi):
    """Polar angle of each spin to ``L`` [rad] (0 for a zero spin), of vectors ``(n, 3)``."""
    norm = np.linalg.norm(chi, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, np.arccos(np.clip(chi[..., 2] / np.where(norm > 0, norm, 1.0), -1.0, 1.0)), 0.0)
