"""Independent reference chains used to validate the fast physics core.

Not a pipeline stage: these functions call the full time-domain LISA
simulation chain (lisagwresponse link responses + pytdi TDI 2.0),
gwmemory (the ``[build]`` extra) and sxs's memory of any mode set (``pip install sxs``), so that tests and the scripts under
``scripts/`` compare memforecast against them in exactly the same way.
"""

from __future__ import annotations

import math

import numpy as np

from . import noise, response, strain
from ..constants import F_MAX_HZ, F_MIN_HZ, MSUN_S, SPEED_OF_LIGHT
from .snr import channel_spectra, direct_fourier_sum, spectrum_scale
from ..runtime.progress import as_progress

#: Half-width of the bands excluded around the zeros of the TDI 2.0 factor
#: in the time-domain comparison, where the time-domain spectra are 0/0 [Hz].
TDI_ZERO_HALF_WIDTH_HZ = 2.0e-4


def strain_time_series(signal, binary, include_memory=True, include_oscillatory=True):
    """Physical h+, hx [strain] against time [s] on the waveform's own samples.

    The memory is the running integral of the windowed rate, so it is zero
    at the segment start and stays at its final value afterwards.
    """
    m_s = binary.mass_msun * MSUN_S
    scale = spectrum_scale(binary.mass_msun, binary.distance_mpc) / m_s  # strain per geometric unit
    times = signal.times * m_s
    if signal.memory_modes is not None:  # every memory mode, each with its own -2Y_lm (physics.md §12)
        h_plus, h_cross = (strain.polarizations(signal.modes, binary.inclination, binary.phase, 0.0)
                           if include_oscillatory else (np.zeros(times.size), np.zeros(times.size)))
        if include_memory:
            rate = _memory_strain_rate(signal, binary)
            memory = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * signal.dt)])
            h_plus, h_cross = h_plus + memory.real, h_cross - memory.imag
        h_plus, h_cross = strain.rotate_polarization(h_plus, h_cross, binary.psi)
        return times, h_plus * scale, h_cross * scale
    memory = None
    if include_memory:
        rate = signal.memory_rate
        dt = signal.dt
        memory = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * dt)])
    if include_oscillatory:
        h_plus, h_cross = strain.polarizations(signal.modes, binary.inclination, binary.phase, binary.psi, memory)
    else:
        h_plus, h_cross = strain.rotate_polarization(
            strain.memory_coefficient(binary.inclination) * memory, np.zeros_like(memory), binary.psi
        )
    return times, h_plus * scale, h_cross * scale


def time_domain_tdi(signal, binary, constellation, include_memory=True, include_oscillatory=True,
                    dt_s=1.0, margin_s=2000.0):
    """TDI 2.0 A, E, T from lisagwresponse link responses and pytdi.

    The strain is padded with zeros before the segment and with its final
    value after it (lisagwresponse's ``ReadStrain`` is zero outside its
    span; the memory must persist).  Spacecraft positions and light times
    are constant: the same static constellation as the fast response.

    Returns
    -------
    t : ndarray
        Sample times [s].
    channels : ndarray, shape (3, N)
        A, E, T (TDI 2.0, fractional frequency).
    """
    from lisagwresponse import ReadStrain
    from pytdi.michelson import X2_ETA, Y2_ETA, Z2_ETA

    times, h_plus, h_cross = strain_time_series(signal, binary, include_memory, include_oscillatory)
    step = times[1] - times[0]
    n_pad = int(math.ceil(margin_s / step))
    before = times[0] - step * np.arange(n_pad, 0, -1)
    after = times[-1] + step * np.arange(1, n_pad + 1)
    t_strain = np.concatenate([before, times, after])
    hp = np.concatenate([np.zeros(n_pad), h_plus, np.full(n_pad, h_plus[-1])])
    hc = np.concatenate([np.zeros(n_pad), h_cross, np.full(n_pad, h_cross[-1])])
    light_time = constellation.arm_length_m / SPEED_OF_LIGHT
    x = constellation.positions_m
    source = ReadStrain(
        t_strain, hp, hc,
        gw_beta=binary.ecliptic_latitude, gw_lambda=binary.ecliptic_longitude,
        orbits=None,
        x={sc: float(x[sc - 1, 0]) for sc in (1, 2, 3)},
        y={sc: float(x[sc - 1, 1]) for sc in (1, 2, 3)},
        z={sc: float(x[sc - 1, 2]) for sc in (1, 2, 3)},
        ltt={link: light_time for link in (12, 23, 31, 13, 32, 21)},
    )
    t = np.arange(times[0] - 0.5 * margin_s, times[-1] + 0.5 * margin_s, dt_s)
    links = source.compute_gw_response(t, link=np.array([12, 23, 31, 13, 32, 21]))
    measurements = {f"eta_{link}": links[:, i] for i, link in enumerate((12, 23, 31, 13, 32, 21))}
    delays = {f"d_{link}": light_time for link in (12, 23, 31, 13, 32, 21)}
    fs = 1.0 / dt_s
    michelson = [combo.build(delays, fs)(measurements) for combo in (X2_ETA, Y2_ETA, Z2_ETA)]
    x2, y2, z2 = (np.nan_to_num(np.asarray(m, dtype=float)) for m in michelson)
    channels = np.stack([(z2 - x2) / math.sqrt(2.0), (x2 - 2.0 * y2 + z2) / math.sqrt(6.0), (x2 + y2 + z2) / math.sqrt(3.0)])
    return t, channels


def _memory_strain_rate(signal, binary):
    """``d(h+ - i hx)_mem / dt`` of every memory mode together, ``sum_lm -2Y_lm dh^mem_lm/dt`` (physics.md §12)."""
    return strain.complex_strain(signal.memory_modes, binary.inclination, binary.phase)


def fast_tdi_spectra(signal, binary, constellation, f_hz, include_memory=True, include_oscillatory=True, tdi="2.0"):
    """Full (not reduced) A, E, T spectra of the fast response at ``f_hz``."""
    m_s = binary.mass_msun * MSUN_S
    scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
    mf = np.ascontiguousarray(np.asarray(f_hz) * m_s)
    t0, dt = float(signal.times[0]), signal.dt

    def transform(series):
        return direct_fourier_sum(np.ascontiguousarray(series, dtype=complex)[None, :], t0, dt, mf)[0] * dt

    h_plus = np.zeros(mf.size, dtype=complex)
    h_cross = np.zeros(mf.size, dtype=complex)
    if include_oscillatory:
        hp_t, hc_t = strain.polarizations(signal.modes, binary.inclination, binary.phase, 0.0)
        h_plus += transform(hp_t) * scale
        h_cross += transform(hc_t) * scale
    if include_memory and signal.memory_modes is not None:
        rate = _memory_strain_rate(signal, binary)
        h_plus += transform(rate.real) / (2j * math.pi * mf) * scale
        h_cross += transform(-rate.imag) / (2j * math.pi * mf) * scale
    elif include_memory:
        memory = transform(signal.memory_rate) / (2j * math.pi * mf)
        h_plus += memory * scale * strain.memory_coefficient(binary.inclination)
    h_plus, h_cross = strain.rotate_polarization(h_plus, h_cross, binary.psi)
    k, u, v = response.sky_basis(binary.ecliptic_longitude, binary.ecliptic_latitude)
    transfer = response.tdi_transfer(f_hz, k, u, v, constellation)
    return channel_spectra(transfer, h_plus, h_cross) * response.full_tdi_factor(f_hz, tdi, constellation.arm_length_m)


def tdi_zero_mask(f_hz, arm_length_m, half_width_hz=TDI_ZERO_HALF_WIDTH_HZ):
    """True away from the zeros ``f = n c / (4 L)`` of the TDI 2.0 factor."""
    spacing = SPEED_OF_LIGHT / (4.0 * arm_length_m)
    distance = np.abs(f_hz - spacing * np.round(f_hz / spacing))
    return distance > half_width_hz


def compare_with_time_domain(signal, binary, constellation, dt_s=1.0, df_hz=1.0e-5,
                             f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ):
    """SNRs of the fast response and of lisagwresponse + pytdi on the same strain.

    Both are evaluated on the same FFT frequencies of the time-domain output
    with the full TDI 2.0 PSD, excluding ``TDI_ZERO_HALF_WIDTH_HZ`` around
    the factor's zeros (where the time-domain spectrum is 0/0).  Both chains
    are linear, so the oscillatory and memory parts are simulated once each
    and summed for the total.

    Returns
    -------
    dict
        For ``"tot"``, ``"osc"`` and ``"mem"``: ``snr_fast``, ``snr_td``,
        ``ratio`` (fast/td) and the normalised ``overlap`` of the spectra.
    """
    spectra = {}
    for name, (with_memory, with_osc) in {"osc": (False, True), "mem": (True, False)}.items():
        t, channels = time_domain_tdi(signal, binary, constellation, with_memory, with_osc, dt_s)
        n_fft = 1 << int(math.ceil(math.log2(max(t.size, 1.0 / (df_hz * dt_s)))))
        f_all = np.fft.rfftfreq(n_fft, dt_s)
        # below the response sampling's and the waveform's Nyquist frequencies
        f_top = min(f_max_hz, 0.45 / dt_s, 0.45 / (signal.dt * binary.mass_msun * MSUN_S))
        keep = (f_all >= f_min_hz) & (f_all <= f_top)
        keep &= tdi_zero_mask(f_all, constellation.arm_length_m)
        f = f_all[keep]
        td = np.fft.rfft(channels, n=n_fft)[:, keep] * dt_s * np.exp(-2j * math.pi * f * t[0])
        fast = fast_tdi_spectra(signal, binary, constellation, f, with_memory, with_osc)
        spectra[name] = (td, fast)
    spectra["tot"] = (spectra["osc"][0] + spectra["mem"][0], spectra["osc"][1] + spectra["mem"][1])
    psd = np.stack([noise.psd(f, ch, "2.0", arm_length_m=constellation.arm_length_m) for ch in "AET"])
    # plain bin widths: trapezoid weights would bridge the excluded gaps
    width = f_all[1] - f_all[0]
    results = {}
    for name in ("tot", "osc", "mem"):
        td, fast = spectra[name]
        snr_td = math.sqrt(4.0 * width * np.sum(np.abs(td) ** 2 / psd))
        snr_fast = math.sqrt(4.0 * width * np.sum(np.abs(fast) ** 2 / psd))
        cross = 4.0 * width * np.sum(np.real(np.conj(td) * fast) / psd)
        results[name] = {
            "snr_fast": snr_fast, "snr_td": snr_td, "ratio": snr_fast / snr_td,
            "overlap": float(cross / (snr_td * snr_fast)),
        }
    return results


def gwmemory_h20(times, modes):
    """The (2,0) memory from ``gwmemory.time_domain_memory`` on the same modes.

    gwmemory needs the m < 0 modes explicitly (given m > 0 only it halves the
    memory); they follow from ``h_{l,-m} = (-1)^l conj(h_lm)``.
    """
    import gwmemory

    full = {}
    for (l, m), h in modes.items():
        full[(l, m)] = np.asarray(h)
        full[(l, -m)] = (-1) ** l * np.conj(h)
    memory, _ = gwmemory.time_domain_memory(h_lm=full, times=np.asarray(times))
    return np.real(memory[(2, 0)])


def gwmemory_memory_modes(times, modes):
    """Every memory mode (l <= 4) from ``gwmemory.time_domain_memory`` on a complete mode set (every m given,
    none built by symmetry), set to 0 at ``times[0]``.  gwmemory differentiates with ``np.gradient``
    (second order): give it finely sampled modes (dt = 0.1 M)."""
    import gwmemory

    memory, _ = gwmemory.time_domain_memory(h_lm={lm: np.asarray(h) for lm, h in modes.items()},
                                            times=np.asarray(times))
    return {lm: np.asarray(h) - np.asarray(h)[0] for lm, h in memory.items()}


def sxs_memory_modes(times, modes, ell_max=4):
    """Every memory mode from sxs's energy-flux term, ``sxs.waveforms.memory.J_E`` (Mitman et al. 2020, Eq. 17b).

    The modes are given to sxs as they are (LAL's convention, every m; sxs's ``-2Y_lm`` is the same
    function, ``tests/test_memory_modes.py``); modes up to ``ell_max`` that are not given are zero, so that
    sxs's output (truncated at its input's largest l) reaches ``ell_max``.  The memory is set to 0 at
    ``times[0]``, as memforecast's is.

    Returns
    -------
    dict
        ``{(l, m): complex ndarray}`` for ``2 <= l <= ell_max``.
    """
    import spherical
    import sxs

    t = np.asarray(times, dtype=float)
    top = max(ell_max, max(l for l, _ in modes))
    data = np.zeros((t.size, spherical.LM_total_size(2, top)), dtype=complex)
    for (l, m), h in modes.items():
        data[:, spherical.LM_index(l, m, 2)] = h
    waveform = sxs.WaveformModes(data, time=t, time_axis=0, modes_axis=1, ell_min=2, ell_max=top, spin_weight=-2)
    memory = sxs.waveforms.memory.J_E(waveform)
    out = {}
    for l in range(2, ell_max + 1):
        for m in range(-l, l + 1):
            h = np.asarray(memory.data[:, memory.index(l, m)])
            out[(l, m)] = h - h[0]
    return out


def stochastic_background_tdi(strain_psd, constellation, duration_s, dt_s, nside=2, seed=None,
                              tdi="1.5", margin_s=60.0, progress=False):
    """TDI A, E, T of an isotropic, unpolarised stochastic background (lisagwresponse + pytdi).

    The background is lisagwresponse's :class:`StochasticBackground`: one
    :class:`StochasticPointSource` per HEALPix pixel (``12 nside^2`` of them, uniform
    sky map), each with independent Gaussian ``h+`` and ``hx`` drawn by its IFFT
    generator, on the static ``constellation`` (constant positions and light times,
    as in :func:`time_domain_tdi`).  The generator of every pixel and polarization
    has the one-sided PSD ``strain_psd / (2 n_pix)``, so that the background's
    total one-sided strain PSD (summed over pixels and both polarizations,
    ``<h_ij h^ij> / 2`` per unit frequency; Allen & Romano 1999, Eq. 2.13) is
    ``strain_psd``.

    Parameters
    ----------
    strain_psd : callable
        Total one-sided strain PSD ``S_h(f)`` [1/Hz] of the background.
    constellation : memforecast.physics.response.Constellation
    duration_s, dt_s : float
        Length and sampling period of the simulated TDI series [s].
    nside : int
        HEALPix resolution of the sky (48 pixels for ``nside = 2`` average the
        response to 0.5 %).
    seed : int, optional
        Seed of numpy's global generator, which lisagwresponse's generators use.
    tdi : {"1.5", "2.0"}
        TDI generation (pytdi's ``X1_ETA`` ... or ``X2_ETA`` ...).

    Returns
    -------
    t : ndarray
        Sample times [s] (the first and last 100 s of TDI output are dropped).
    channels : ndarray, shape (3, N)
        A, E, T in fractional frequency.
    """
    import healpy
    from lisagwresponse import StochasticBackground
    from lisagwresponse.psd import ifft_generator

    tdi = noise.check_tdi(tdi)
    n_pix = healpy.nside2npix(nside)
    links = (12, 23, 31, 13, 32, 21)
    light_time = constellation.arm_length_m / SPEED_OF_LIGHT
    orbit = _static_orbit(constellation, links, light_time)
    size = int(round(duration_s / dt_s))
    if seed is not None:
        np.random.seed(seed)
    background = StochasticBackground(
        skymap=np.ones(n_pix), generator=ifft_generator(lambda f: strain_psd(f) / (2.0 * n_pix)),
        t0=0.0, dt=dt_s, size=size, margin=margin_s, optim=True, orbits="static constellation",
    )
    t = np.arange(size) * dt_s
    response_links = _background_links(background, n_pix, orbit, t, links, progress)
    keep, channels = _michelson_aet(response_links, links, light_time, dt_s, size, tdi)
    return t[keep], channels


def _background_links(background, n_pix, orbit, t, links, progress):
    """Link responses ``(N, 6)`` of the background: the sum over its HEALPix point sources, pixel by pixel."""
    response_links = np.zeros((t.size, len(links)))
    with as_progress(progress, total=n_pix, desc="sky pixels", unit="pixel") as bar:
        for pixel in range(n_pix):
            source = background.point_source(pixel, **orbit)
            response_links += source.compute_gw_response(t, np.array(links))
            bar.update(1)
    return response_links


def _static_orbit(constellation, links, light_time):
    """lisagwresponse's orbit arguments of the static constellation: constant positions and light times."""
    x = constellation.positions_m
    return dict(
        x={sc: float(x[sc - 1, 0]) for sc in (1, 2, 3)},
        y={sc: float(x[sc - 1, 1]) for sc in (1, 2, 3)},
        z={sc: float(x[sc - 1, 2]) for sc in (1, 2, 3)},
        ltt={link: light_time for link in links},
    )


def _michelson_aet(response_links, links, light_time, dt_s, size, tdi):
    """pytdi's Michelson X, Y, Z of the link responses and A, E, T (docs/physics.md §5, Eqs. 11-12).

    Returns the kept slice (the first and last 100 s dropped) and the channels, shape (3, N).
    """
    from pytdi import michelson

    measurements = {f"eta_{link}": response_links[:, i] for i, link in enumerate(links)}
    delays = {f"d_{link}": light_time for link in links}
    combos = (michelson.X1_ETA, michelson.Y1_ETA, michelson.Z1_ETA) if tdi == "1.5" else (
        michelson.X2_ETA, michelson.Y2_ETA, michelson.Z2_ETA)
    xyz = [np.asarray(c.build(delays, 1.0 / dt_s)(measurements), dtype=float) for c in combos]
    # drop the start-up samples where the TDI delays reach before the series
    keep = slice(int(math.ceil(100.0 / dt_s)), size - int(math.ceil(100.0 / dt_s)))
    xs, ys, zs = (m[keep] for m in xyz)
    channels = np.stack([(zs - xs) / math.sqrt(2.0), (xs - 2.0 * ys + zs) / math.sqrt(6.0), (xs + ys + zs) / math.sqrt(3.0)])
    return keep, channels


def welch_psd(channels, dt_s, segment_s):
    """One-sided Welch PSD (Hann window, 50 % overlap) of each row of ``channels``.

    Returns
    -------
    f : ndarray
        Frequencies [Hz] (the zero bin dropped).
    psd : ndarray, shape (n_channels, F)
        Mean periodogram [1/Hz]; each value averages ``2 duration / segment_s - 1``
        segments.
    """
    from scipy.signal import welch

    f, p = welch(channels, fs=1.0 / dt_s, window="hann", nperseg=int(round(segment_s / dt_s)), axis=-1)
    return f[1:], p[:, 1:]


#: The two simulations of :func:`stochastic_projection_check`: (first and last
#: frequency of their bands [Hz], sampling period [s], duration [s], Welch segment [s]).
#: Both sample the highest frequency of their band 12.5 times per cycle and give each
#: lowest band (a third of a decade) about 3500 independent periodogram values (1.7 %).
STOCHASTIC_RUNS = (
    ((1.0e-4, 1.0e-3), 80.0, 3.2e7, 2.0e5),
    ((1.0e-3, 1.0e-2), 8.0, 3.2e6, 2.0e4),
)


def stochastic_projection_check(constellation, nside=2, seed=0, bands_per_decade=3, runs=STOCHASTIC_RUNS,
                                tdi="1.5", progress=False):
    """Measured TDI PSDs of a simulated isotropic background against :func:`memforecast.physics.noise.galactic_psd`'s projection.

    Simulates (:func:`stochastic_background_tdi`) a background of total strain PSD
    ``S_h(f) = 1e-40 (1e-3 Hz / f)^2`` [1/Hz] for each run of ``runs`` (long and
    coarsely sampled for the low band, short and finely sampled for the high band),
    estimates the A, E, T PSDs with :func:`welch_psd` and averages them in
    logarithmic bands.  The prediction is ``S_h R`` with ``R``
    :func:`memforecast.physics.response.sky_averaged_response` times the TDI factor: the
    projection ``galactic_psd`` applies to a physical background, ``k S_gal`` with ``k`` the
    factor of its convention (:func:`memforecast.physics.noise.galactic_channel_factor`).  It checks the
    projection, not which sensitivity the fit is a term of (docs/galactic.md).

    Returns
    -------
    dict
        ``f`` (band centres [Hz]), ``ratio`` (shape (3, bands): measured / predicted
        for A, E, T), ``sigma`` (expected relative standard error of each band from
        its number of averaged periodogram values), ``welch`` (the raw
        ``(f, measured, predicted)`` per run, for figures).
    """
    def strain_psd(f):
        return 1.0e-40 * (1.0e-3 / np.maximum(f, 1.0e-8)) ** 2

    centres, ratios, sigmas, raw = [], [], [], []
    for i, ((f_lo, f_hi), dt_s, duration_s, segment_s) in enumerate(runs):
        _, channels = stochastic_background_tdi(strain_psd, constellation, duration_s, dt_s, nside=nside,
                                                seed=seed + i, tdi=tdi, progress=progress)
        f, measured = welch_psd(channels, dt_s, segment_s)
        predicted = np.stack([
            strain_psd(f) * response.sky_averaged_response(f, ch, constellation.arm_length_m, reduced=False, tdi=tdi)
            for ch in response.CHANNELS
        ])
        raw.append((f, measured, predicted))
        n_bands = int(round(bands_per_decade * math.log10(f_hi / f_lo)))
        edges = np.geomspace(f_lo, f_hi, n_bands + 1)
        n_segments = 2.0 * channels.shape[1] * dt_s / segment_s - 1.0
        for lo, hi in zip(edges[:-1], edges[1:]):
            inside = (f >= lo) & (f < hi)
            centres.append(math.sqrt(lo * hi))
            ratios.append(measured[:, inside].sum(axis=1) / predicted[:, inside].sum(axis=1))
            # Hann-windowed Welch with 50 % overlap: ~ 1/(0.95 n_segments) variance per bin
            sigmas.append(1.0 / math.sqrt(0.95 * n_segments * inside.sum()))
    return {"f": np.array(centres), "ratio": np.array(ratios).T, "sigma": np.array(sigmas), "welch": raw}
