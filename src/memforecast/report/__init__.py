"""Tables (CSV, Parquet, LaTeX, text) and figures (matplotlib) of memforecast results."""
