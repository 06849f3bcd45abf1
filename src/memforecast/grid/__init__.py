"""SNR grids: offline builder (:mod:`.build`), file layout (:mod:`.schema`), lookups (:mod:`.interp`)."""

from .interp import SNRGrid, load_grid

__all__ = ["SNRGrid", "load_grid"]
