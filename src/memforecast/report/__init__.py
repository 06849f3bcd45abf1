"""Tables (CSV, Parquet, LaTeX, text) and figures (matplotlib) of memforecast results.

It writes; it computes nothing that a command computes (docs/design.md §2.24). The result objects
of :mod:`memforecast.commands` call it from their ``write`` and ``plot`` methods, so that a notebook
and the command line write the same bytes:

* :mod:`~memforecast.report.tables`: the forecast table (one row per model and duration) as CSV,
  Parquet, LaTeX and text, with fixed float formats so that the files compare byte for byte;
* :mod:`~memforecast.report.figures`: the P(max) and waterfall figures (matplotlib, Agg), as PNG
  and PDF without timestamps;
* :mod:`~memforecast.report.outputs`: everything ``memforecast forecast`` writes into its output
  directory, with ``forecast.json``, the record of the run;
* :mod:`~memforecast.report.systematics_outputs`: the files of a systematics table (the same
  universes on several grids);
* :mod:`~memforecast.report.bundle`: the science-report bundle of ``memforecast report``, its files
  and ``index.md``.

May import: everything below it (:mod:`memforecast.errors`, :mod:`memforecast.constants`, ``runtime/``,
``physics/``, ``grid/``, ``population/``) and its own modules; nothing of ``commands/`` or ``cli/``.
"""
