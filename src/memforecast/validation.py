"""Independent reference chains used to validate the fast physics core.

Not a pipeline stage: these functions call the full time-domain LISA
simulation chain (lisagwresponse link responses + pytdi TDI 2.0) and
gwmemory, all from the ``[build]`` extra, so that tests and the scripts under
``scripts/`` compare memforecast against them in exactly the same way.
"""

from __future__ import annotations

import math

import numpy as np

from . import noise, response, strain
from .constants import F_MAX_HZ, F_MIN_HZ, MSUN_S, SPEED_OF_LIGHT
from .snr import channel_spectra, direct_fourier_sum, spectrum_scale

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
    if include_memory:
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
