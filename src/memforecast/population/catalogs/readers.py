"""The catalogue readers under their first module's name: every public name it had, from where it lives now.

``from memforecast.population.catalogs.readers import X`` keeps working for each of them; new code imports
from the package (:mod:`memforecast.population.catalogs`) or the module that defines the name
(docs/design.md §2.18):

* :mod:`~memforecast.population.catalogs.registry`: the formats by file-name ending, :func:`register_format`;
* :mod:`~memforecast.population.catalogs.parquet`, :mod:`~memforecast.population.catalogs.text`,
  :mod:`~memforecast.population.catalogs.hdf5`: one reader per format;
* :mod:`~memforecast.population.catalogs.columns`: column maps and the columns a file gives;
* :mod:`~memforecast.population.catalogs.units`: the unit checks;
* :mod:`~memforecast.population.catalogs.events`: validation, with counted drops;
* :mod:`~memforecast.population.catalogs.model`: files, models, directories.
"""

from memforecast.errors import CatalogueError, InputError, MissingDependencyError
from memforecast.runtime.provenance import file_checksum

from .columns import (AZIMUTH_COLUMNS, EVENT_COLUMNS, KNOWN_COLUMNS, MASS_FRAMES, OPTION_KEYS, SPIN_COLUMNS,
                      UNIT_OPTIONS, RawColumns, mass_frame, parse_column_map, unit_options)
from .events import DROP_REASONS, aligned_spins, validate_events
from .hdf5 import HDF5_SUFFIXES, PANDAS_TABLE_FIX, read_hdf5_columns
from .model import (DOCUMENTATION_PREFIXES, DOCUMENTATION_SUFFIXES, READ_THREADS, SKIPPED_DOCUMENTATION, SKIPPED_HIDDEN,
                    Catalogue, ModelList, PopulationModel, catalog_layout, catalogue_files, describe_skipped,
                    is_documentation, read_catalogue, read_model)
from .parquet import CATALOGUE_META_KEY, PARQUET_COLUMNS, PARQUET_SUFFIXES, read_parquet_columns
from .registry import accepted_endings, catalogue_format, register_format
from .text import COMMENT_PREFIXES, COMPRESSIONS, TEXT_SUFFIXES, read_text_columns
from .units import ANGLE_SLACK, LOG10_MASS_LIMIT, REDSHIFT_LIMIT, check_units

__all__ = ["ANGLE_SLACK", "AZIMUTH_COLUMNS", "CATALOGUE_META_KEY", "COMMENT_PREFIXES", "COMPRESSIONS", "Catalogue",
           "CatalogueError", "DOCUMENTATION_PREFIXES", "DOCUMENTATION_SUFFIXES", "DROP_REASONS", "EVENT_COLUMNS",
           "HDF5_SUFFIXES", "InputError", "KNOWN_COLUMNS", "LOG10_MASS_LIMIT", "MASS_FRAMES", "MissingDependencyError",
           "ModelList", "OPTION_KEYS", "PANDAS_TABLE_FIX", "PARQUET_COLUMNS", "PARQUET_SUFFIXES", "PopulationModel",
           "READ_THREADS", "REDSHIFT_LIMIT", "RawColumns", "SKIPPED_DOCUMENTATION", "SKIPPED_HIDDEN", "SPIN_COLUMNS",
           "TEXT_SUFFIXES", "UNIT_OPTIONS", "accepted_endings", "aligned_spins", "catalog_layout", "catalogue_files",
           "catalogue_format", "check_units", "describe_skipped", "file_checksum", "is_documentation", "mass_frame",
           "parse_column_map", "read_catalogue", "read_hdf5_columns", "read_model", "read_parquet_columns",
           "read_text_columns", "register_format", "unit_options", "validate_events"]
