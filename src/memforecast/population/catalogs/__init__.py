"""Population catalogues: readers of 1-year files, one module per format, and the synthetic presets.

``read_model(directory)`` reads one population model (a directory of 1-year files);
``load_models(root=None, names=None)`` reads several, by default the shipped synthetic
presets under ``catalogs/`` (``$MEMFORECAST_CATALOGS`` overrides the location).
``register_format(name, endings, reader)`` reads a format of one's own (docs/design.md §2.18).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ...errors import CatalogueError, InputError
from ...physics.params import check_name, check_names
from ...runtime.resources import default_catalog_root
from .columns import parse_column_map, select_columns
from .model import Catalogue, ModelList, PopulationModel, catalog_layout, describe_skipped, read_catalogue, read_model
from .registry import CatalogueFormat, catalogue_formats, register_format, unregister_format
from .synthetic import PRESETS

if TYPE_CHECKING:
    from ...runtime.executors import Executor


def load_models(root: str | os.PathLike[str] | None = None, names: Sequence[str] | None = None,
                columns: str | Mapping[str, Any] | None = None, strict: bool = False,
                executor: Executor | None = None) -> ModelList:
    """Read population models.

    Parameters
    ----------
    root : str, optional
        A model directory, or a directory of model directories (default: the shipped presets).
    names : list of str, optional
        Models to keep (default: all found under ``root``).
    columns : str or dict, optional
        Column map of the files (``"z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6"`` for headerless text, or renames
        and units: ``frame=detector``, ``angles=deg``; :func:`~memforecast.population.catalogs.columns.parse_column_map`).
    strict : bool
        Raise :class:`~memforecast.errors.CatalogueError` at the first faulty event of a file (its line and
        every check it fails) instead of dropping and counting the faulty events.
    executor : object with a ``.map``, optional
        Where each model's files are read (default: a few threads of this process); the models do not depend on it.

    Returns
    -------
    ModelList
        A list of :class:`PopulationModel`; its ``skipped`` names the root's entries that are neither
        models nor read, with the reason (see :func:`memforecast.population.catalogs.model.catalog_layout`).
    """
    check_name(root, "root", path=True, optional=True)
    check_names(names, "names")
    if columns is not None and not isinstance(columns, (str, Mapping)):
        raise InputError(f"`columns` must be a column map ('z=0,m1=Mass1' or a dict), got {columns!r}",
                         parameter="columns")
    root = root or default_catalog_root()
    directories, skipped = catalog_layout(root)
    found = {os.path.basename(os.path.normpath(d)): d for d in directories}
    if names:
        unknown = [n for n in names if n not in found]
        if unknown:
            raise CatalogueError(f"no model {unknown} under {root}; models there: {sorted(found)}")
        directories = [found[n] for n in names]
    return ModelList([read_model(d, columns=columns, strict=strict, executor=executor) for d in directories], root=root, skipped=skipped)


__all__ = ["Catalogue", "CatalogueError", "CatalogueFormat", "ModelList", "PopulationModel", "describe_skipped",
           "PRESETS", "catalogue_formats", "default_catalog_root", "load_models", "parse_column_map", "read_catalogue",
           "read_model", "register_format", "select_columns", "unregister_format"]
