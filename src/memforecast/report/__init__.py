"""Tables (CSV, Parquet, LaTeX, text) and figures (matplotlib) of memforecast results.

It writes; it computes nothing that a command computes (docs/design.md §2.24).

May import: everything below it (:mod:`memforecast.errors`, :mod:`memforecast.constants`, ``runtime/``,
``physics/``, ``grid/``, ``population/``) and its own modules; nothing of ``commands/`` or ``cli/``.
"""
