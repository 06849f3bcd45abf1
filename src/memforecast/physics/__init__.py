"""The physics layer: one binary, from its waveform to its SNRs, exactly (docs/physics.md).

Its modules, in the order the data flows:

* :mod:`~memforecast.physics.params`: the ``Binary`` record, parameter ranges, the cosmology;
* :mod:`~memforecast.physics.waveforms`: the oscillatory modes of SEOBNRv5HM, IMRPhenomTHM, NRHybSur3dq8_CCE;
* :mod:`~memforecast.physics.memory`: the (2,0) displacement memory from the balance law;
* :mod:`~memforecast.physics.strain`: spin-weighted harmonics and the polarisations;
* :mod:`~memforecast.physics.response`: the static constellation's TDI response;
* :mod:`~memforecast.physics.noise`: the SciRD PSDs; :mod:`~memforecast.physics.instrument`, the other
  noise budgets and tabulated PSDs; :mod:`~memforecast.physics.galactic`, the Galactic foreground;
* :mod:`~memforecast.physics.dispersion`: the Bayes-factor models of ``log10 B``;
* :mod:`~memforecast.physics.fourier`, :mod:`~memforecast.physics.signals`,
  :mod:`~memforecast.physics.snr`: the Fourier transforms and the inner product, one binary's signal
  and its TDI spectra, and :func:`~memforecast.physics.snr.compute_snr`;
* :mod:`~memforecast.physics.gaps`: data-gap models;
* :mod:`~memforecast.physics.validation`, :mod:`~memforecast.physics.bfnoise`,
  :mod:`~memforecast.physics.fisher` (with :mod:`~memforecast.physics.derivatives` and
  :mod:`~memforecast.physics.covariance`): the independent reference chains, the Bayes-factor noise
  study and the Fisher matrix of one binary.

May import: :mod:`memforecast.errors`, :mod:`memforecast.constants`, ``runtime/`` and its own
modules; nothing of ``grid/``, ``population/``, ``report/``, ``commands/`` or ``cli/`` (docs/design.md §3).
"""
