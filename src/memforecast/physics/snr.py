r"""Direct SNR of one binary: SNR_tot, SNR_mem, Bayes factor (:func:`~memforecast.physics.snr.compute_snr`).

``SNR_tot`` is the SNR of the oscillatory signal plus its memory, ``SNR_mem`` that of the
memory alone, each :math:`\sqrt{\langle h|h \rangle}` with the noise-weighted inner product over the TDI channels
(the paper's, Sec. II; docs/physics.md §8) with ``f`` in [1e-4, 1e-1] Hz.  The mean
log10 Bayes factor for memory in the peaked-likelihood approximation (paper
Sec. III C) is :math:`\mathrm{SNR}_\mathrm{mem}^2 / (2 \ln 10)` (the paper's fitted 0.2172 SNR_mem^2).

The steps before are in two modules, whose names are all re-exported here (``__all__``), so
that ``snr.channel_signals``, ``snr.inner_product`` and the rest keep their names:
:mod:`memforecast.physics.fourier` (the per-mass frequency grid, the Fourier transforms,
the inner product and its noise PSDs; docs/physics.md §4, §8) and
:mod:`memforecast.physics.signals` (one binary's modes and memory rate, cached, and their
spectra in the TDI channels; docs/physics.md §2-§5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from . import noise, response
from ..constants import F_MAX_HZ, F_MIN_HZ
from ..errors import InputError
from .dispersion import log10_bayes_factor
from .fourier import (
    LOW_FREQUENCY_BINS,
    LOW_FREQUENCY_PER_DECADE,
    PAD_FACTOR,
    FrequencyGrid,
    direct_fourier_sum,
    fourier_transform,
    frequency_grid,
    inner_product,
    noise_psd_reduced,
    trapezoid_weights,
)
from .signals import (
    ChannelSignals,
    GeometricSignal,
    binary_signal,
    channel_signals,
    channel_spectra,
    mask_gaps,
    polarization_spectra,
    prepare_signal,
    spectrum_scale,
    tapered_signal,
)
from .params import Binary, binary_keywords, check_name, check_number, check_spin_vector
from .waveforms import check_waveform_keywords, model_version

if TYPE_CHECKING:
    from .instrument import InstrumentNoise

#: Defined here, in :mod:`~memforecast.physics.fourier` and in :mod:`~memforecast.physics.signals`
#: (``log10_bayes_factor``: :mod:`~memforecast.physics.dispersion`); every name is importable from here.
__all__ = [
    "SNRResult", "snr_of_signal", "channel_snrs", "compute_snr", "log10_bayes_factor",
    "PAD_FACTOR", "LOW_FREQUENCY_BINS", "LOW_FREQUENCY_PER_DECADE", "FrequencyGrid", "trapezoid_weights",
    "frequency_grid", "direct_fourier_sum", "fourier_transform", "noise_psd_reduced", "inner_product",
    "GeometricSignal", "prepare_signal", "tapered_signal", "mask_gaps", "channel_spectra", "spectrum_scale",
    "polarization_spectra", "ChannelSignals", "channel_signals", "binary_signal",
]


@dataclass(frozen=True)
class SNRResult:
    r"""SNRs of one binary.

    Attributes
    ----------
    snr_tot, snr_mem, snr_osc : float
        SNR of oscillatory + memory, memory only, oscillatory only.
    log10_bayes_factor : float
        Mean :math:`\log_{10} B = \mathrm{SNR}_\mathrm{mem}^2 / (2 \ln 10)` (paper Sec. III C).
    mass_msun : float
        Detector-frame total mass used [Msun].
    redshift : float
        From ``d_L`` (Planck15).
    model, modes, memory_terms, tdi : str
    terms_used : tuple of str
    galactic : bool
    galactic_convention : str or None
        What the Galactic fit was read as a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`);
        None without the foreground.
    noise : dict or None
        The instrument noise (:meth:`memforecast.physics.noise.InstrumentNoise.to_dict`); None for the
        default SciRD budget (and then left out of ``to_dict``).
    snr_mem_modes : dict
        ``{(l, m): SNR of that memory mode alone}``: every memory mode of the full sum with
        ``memory_terms="energy-flux"`` (``l <= 4``, every m; docs/physics.md §12), ``{(2, 0): snr_mem}``
        for the five-term formula (whose memory is that mode alone; then left out of ``to_dict``).  The
        modes' SNRs do not add in quadrature to ``snr_mem``: the modes overlap in the channels.
    """

    snr_tot: float
    snr_mem: float
    snr_osc: float
    log10_bayes_factor: float
    mass_msun: float
    redshift: float
    model: str
    model_version: str
    modes: str
    memory_terms: str
    terms_used: tuple[str, ...]
    tdi: str
    galactic: bool
    galactic_convention: str | None = None
    noise: dict[str, Any] | None = None
    snr_mem_modes: dict[tuple[int, int], float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (``snr_mem_modes`` keyed ``"l,m"``, only for the full energy-flux sum)."""
        out = asdict(self)
        out["terms_used"] = list(self.terms_used)
        if self.noise is None:
            del out["noise"]  # the default SciRD budget: the output of before budgets existed
        if self.memory_terms == "energy-flux" and self.snr_mem_modes is not None:
            out["snr_mem_modes"] = {f"{l},{m}": value for (l, m), value in self.snr_mem_modes.items()}
        else:
            del out["snr_mem_modes"]  # the five-term memory is the (2,0) mode alone: snr_mem
        return out


def snr_of_signal(signal, binary, tdi="2.0", galactic=False, observation_years=4.0,
                  constellation=None, orbits=None, f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ, galactic_convention=None,
                  noise_budget=None):
    """SNR_tot, SNR_mem and SNR_osc of a prepared signal for one binary.

    ``tdi`` only labels the result: TDI 1.5 and 2.0 give identical SNRs for
    a static equal-arm constellation, the common factor being cancelled
    analytically (:func:`memforecast.physics.noise.reduced_psd`).

    Returns
    -------
    tuple of float
        ``(snr_tot, snr_mem, snr_osc)``.
    """
    noise.check_tdi(tdi)
    c = channel_signals(signal, binary, galactic, observation_years, constellation, orbits, f_min_hz, f_max_hz,
                        galactic_convention, noise_budget)
    return channel_snrs(c)[:3]


def channel_snrs(c):
    """SNR_tot, SNR_mem, SNR_osc and each memory mode's SNR of a binary's channel spectra.

    Parameters
    ----------
    c : ChannelSignals

    Returns
    -------
    tuple
        ``(snr_tot, snr_mem, snr_osc, snr_mem_modes)``; ``snr_mem_modes`` is ``{(l, m): SNR}`` of each memory
        mode alone when ``c.memory_modes`` holds them, else ``{(2, 0): snr_mem}`` (the five-term memory).
    """
    snr_mem = math.sqrt(inner_product(c.memory, c.memory, c.psd, c.weights_hz))
    snr_osc = math.sqrt(inner_product(c.oscillatory, c.oscillatory, c.psd, c.weights_hz))
    tot = c.oscillatory + c.memory
    snr_tot = math.sqrt(inner_product(tot, tot, c.psd, c.weights_hz))
    if c.memory_modes is None:
        return snr_tot, snr_mem, snr_osc, {(2, 0): snr_mem}
    modes = {lm: math.sqrt(max(inner_product(x, x, c.psd, c.weights_hz), 0.0)) for lm, x in c.memory_modes.items()}
    return snr_tot, snr_mem, snr_osc, modes


#: The TDI generations (``tdi=``).
TDI_GENERATIONS = ("1.5", "2.0")


def check_options(**options: Any) -> None:
    """Check the noise and waveform options of a public function before any waveform is made.

    Each option given (not None) of ``tdi`` (a generation of :data:`TDI_GENERATIONS`), ``observation_years``,
    ``f_min_hz``, ``f_max_hz``, ``n_cycles``, ``f_start_hz`` and ``dt`` (finite numbers > 0), ``model``,
    ``modes``, ``memory_terms``, ``mass_frame`` and ``galactic_convention`` (names); others are not checked here.

    Raises
    ------
    memforecast.errors.InputError
        Naming the option as the caller typed it (``"`observation_years` must be a number, got '4'"``).
    """
    for name, value in options.items():
        if value is None:
            continue
        if name == "tdi":
            if isinstance(value, bool) or not isinstance(value, (str, int, float)) or str(value) not in TDI_GENERATIONS:
                raise InputError(f"`tdi={value!r}` is not a TDI generation; use '1.5' or '2.0'", parameter="tdi")
        elif name in ("observation_years", "f_min_hz", "f_max_hz", "n_cycles", "f_start_hz", "dt"):
            check_number(value, name, above=0)
        elif name in ("model", "modes", "memory_terms", "mass_frame", "galactic_convention"):
            check_name(value, name)


def compute_snr(mass_msun: float | Binary, q: float | None = None, chi1z: float | None = None,
                chi2z: float | None = None, distance_mpc: float | None = None, inclination: float | None = None,
                phase: float | None = None, psi: float | None = None, ra: float | None = None, dec: float | None = None,
                ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None,
                t_c: float | None = None, *, tdi: str = "2.0", galactic: bool = False, observation_years: float = 4.0,
                galactic_convention: str | None = None, noise_budget: str | dict | InstrumentNoise | None = None,
                f_min_hz: float = F_MIN_HZ, f_max_hz: float = F_MAX_HZ, orbits: object = None,
                constellation: response.Constellation | None = None, gaps_s: Sequence[tuple[float, float]] | None = None,
                gap_taper_s: float | None = None, chi1: float | Sequence[float] | None = None,
                chi2: float | Sequence[float] | None = None, **waveform: Any) -> SNRResult:
    """SNR_tot, SNR_mem and the mean log10 Bayes factor of one binary.

    ``compute_snr(binary)`` with a :class:`~memforecast.physics.params.Binary` gives the same numbers as its
    parameters spelt out (``compute_snr(1e6, 1.5, ..., ecliptic_longitude=..., ecliptic_latitude=...)``).

    Parameters
    ----------
    mass_msun : float or Binary
        Total mass [Msun], detector frame unless ``mass_frame="source"``; or a
        :class:`~memforecast.physics.params.Binary` (detector frame), and then no other parameter of the binary.
    q, chi1z, chi2z : float
        Mass ratio ``>= 1`` and aligned spins (needed without a Binary, as ``distance_mpc``, ``inclination``,
        ``phase``, ``psi`` and a sky position; ``chi1, chi2`` give the spins as vectors instead).
    distance_mpc : float
        Luminosity distance [Mpc].
    inclination, phase, psi : float
        ``iota``, ``phi_ref`` (LAL meaning), polarization [rad].
    ra, dec : float, optional
        ICRS sky position [rad] (converted with astropy).
    ecliptic_longitude, ecliptic_latitude : float, optional
        Sky position [rad]; give either these or ``ra, dec``.
    t_c : float, optional
        Merger time [s]: the constellation is frozen there (lisaorbits); default 0.
    tdi : {"2.0", "1.5"}
        TDI generation of the A, E, T channels (docs/physics.md §5); it sets the common factor of
        signal and noise, and the default ``"2.0"`` is that of the shipped grid.
    galactic : bool
        Add the Galactic confusion noise for ``observation_years``.
    galactic_convention : {"tn-6link", "one-channel"}, optional
        What the Galactic fit is a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`;
        default :data:`memforecast.physics.noise.DEFAULT_GALACTIC_CONVENTION`).
    noise_budget : str, dict or memforecast.physics.noise.InstrumentNoise, optional
        The instrument noise: a name of :data:`memforecast.physics.noise.NOISE_BUDGETS`, a dict of
        :func:`memforecast.physics.noise.instrument_noise` keywords (amplitudes, scales, ``psd_file``, whose
        PSDs are read as TDI ``tdi``) or a resolved one; default the SciRD requirement (docs/noise.md).
    f_min_hz, f_max_hz : float
        Band of the inner product [Hz].
    orbits : lisaorbits.Orbits, optional
        Default ``lisaorbits.EqualArmlengthOrbits()``.
    constellation : memforecast.physics.response.Constellation, optional
        Overrides ``orbits`` and ``t_c``.
    gaps_s : sequence of (start, end), optional
        Data gaps relative to the merger [s]: the strain and the memory rate are zeroed there
        (:func:`mask_gaps`; docs/gaps.md §3). Default: none.
    gap_taper_s : float, optional
        Taper of each gap's edges [s] (:func:`mask_gaps`).
    chi1, chi2 : float or (float, float, float), optional
        The spins as vectors ``(x, y, z)`` in the L0 frame at the reference frequency (docs/conventions.md §11;
        ``|chi| <= 1``), instead of ``chi1z, chi2z``; one number is the z component.  In-plane components need a
        precessing model (``model="SEOBNRv5PHM"`` or ``"IMRPhenomTPHM"``).  With a Binary, their z components
        must be the Binary's.
    **waveform
        ``model``, ``modes``, ``memory_terms``, ``mass_frame``, ``n_cycles``, ``f_start_hz``, ``dt``:
        the waveform and its conditioning, with their defaults, as in :func:`binary_signal`
        (``memory_terms`` default: ``"energy-flux"`` for the precessing models, the five-term ``"all"`` else)
        (:data:`memforecast.physics.waveforms.WAVEFORM_KEYWORDS`). The model is ``model``, the command
        line's ``--waveform``.

    Returns
    -------
    SNRResult

    Raises
    ------
    memforecast.errors.InputError
        For a parameter out of its range or missing, a Binary with other parameters of the binary, or a
        keyword that is not a waveform keyword (``waveform=``: the model is ``model``).
    """
    check_waveform_keywords(waveform, "compute_snr")
    check_options(tdi=tdi, observation_years=observation_years, f_min_hz=f_min_hz, f_max_hz=f_max_hz, **waveform)
    chi1z, chi2z, inplane = _spin_keywords(mass_msun, chi1z, chi2z, chi1, chi2)
    given = dict(q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc, inclination=inclination, phase=phase,
                 psi=psi, ra=ra, dec=dec, ecliptic_longitude=ecliptic_longitude,
                 ecliptic_latitude=ecliptic_latitude, t_c=t_c)
    binary, signal, redshift = binary_signal(
        **binary_keywords(mass_msun, given, waveform.get("mass_frame", "detector")), **waveform, **inplane)
    if gaps_s is not None:
        signal = mask_gaps(signal, binary.mass_msun, gaps_s, gap_taper_s)
    convention = noise.check_galactic_convention(
        noise.DEFAULT_GALACTIC_CONVENTION if galactic_convention is None else galactic_convention)
    instrument = noise.as_instrument_noise(noise_budget, tdi=str(tdi))
    noise.check_tdi(tdi)
    channels = channel_signals(signal, binary, galactic, observation_years, constellation, orbits, f_min_hz,
                               f_max_hz, convention, instrument)
    snr_tot, snr_mem, snr_osc, snr_mem_modes = channel_snrs(channels)
    return SNRResult(
        snr_tot=snr_tot, snr_mem=snr_mem, snr_osc=snr_osc,
        log10_bayes_factor=float(log10_bayes_factor(snr_mem)),
        mass_msun=binary.mass_msun, redshift=redshift, model=signal.model, model_version=model_version(signal.model),
        modes=signal.mode_set, memory_terms=signal.memory_terms, terms_used=signal.terms_used, tdi=str(tdi),
        galactic=bool(galactic), galactic_convention=convention if galactic else None,
        noise=None if instrument.is_default else instrument.to_dict(), snr_mem_modes=snr_mem_modes,
    )


def _spin_keywords(first, chi1z, chi2z, chi1, chi2):
    """``(chi1z, chi2z, in-plane keywords)`` from the spins as given: z spins, or vectors ``chi1, chi2``.

    Raises
    ------
    memforecast.errors.InputError
        For a spin given both as ``chi1z`` and as ``chi1`` (likewise 2), a vector that is not three finite
        components with ``|chi| <= 1``, or a vector whose z component contradicts a Binary's.
    """
    inplane = {}
    z = {"chi1z": chi1z, "chi2z": chi2z}
    for name, vector in (("chi1", chi1), ("chi2", chi2)):
        if vector is None:
            continue
        if z[name + "z"] is not None:
            raise InputError(f"give the spin once: `{name}z` or the vector `{name}`, not both", parameter=name)
        x, y, vz = check_spin_vector(vector, name)
        if isinstance(first, Binary):
            if vz != getattr(first, name + "z"):
                raise InputError(f"`{name}={vector!r}` has z component {vz:g}, but the Binary's {name}z is "
                                 f"{getattr(first, name + 'z'):g}: give the same z, or the parameters without a Binary",
                                 parameter=name)
        else:
            z[name + "z"] = vz
        if x or y:
            inplane[name + "_inplane"] = (x, y)
    return z["chi1z"], z["chi2z"], inplane
