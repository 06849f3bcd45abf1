"""The population layer: catalogues, universes, statistics and the forecasts made of them.

* :mod:`~memforecast.population.catalogs`: population models from files (one reader per
  format) and the synthetic presets;
* :mod:`~memforecast.population.universes`: resampled universes with fresh extrinsic draws,
  looked up on a grid;
* :mod:`~memforecast.population.stats`: threshold counts, P(max SNR_mem > x), the cumulative
  Bayes factor;
* :mod:`~memforecast.population.forecast`, :mod:`~memforecast.population.systematics`: the
  forecasts of a run, and the same universes on several grids;
* :mod:`~memforecast.population.maps`, :mod:`~memforecast.population.precision`: waterfall and
  detectability planes, and the Fisher precision of a population's loud events.

May import: everything below it (:mod:`memforecast.errors`, :mod:`memforecast.constants`,
``runtime/``, ``physics/``, ``grid/``) and its own modules; nothing of ``report/``, ``commands/``
or ``cli/`` (docs/design.md §3).
"""
