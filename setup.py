"""Build step: copy the shipped data (top-level ``grids/`` and ``catalogs/``) into the package.

The repository keeps the default SNR grid and the synthetic presets at its top level; a wheel
must carry them inside ``memforecast`` so that an installed package finds them from any
directory (``memforecast.runtime.resources.shipped_path``).  Everything else is in ``pyproject.toml``.
"""

import os
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
#: (source directory under the repository root, file endings copied)
SHIPPED = (("grids", (".parquet", ".toml", ".md")), ("catalogs", (".parquet", ".md")))


class BuildPyWithShippedData(build_py):
    """``build_py`` that also copies ``grids/`` and ``catalogs/`` to ``memforecast/shipped/``."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads them from the source tree
        for directory, endings in SHIPPED:
            source = os.path.join(HERE, directory)
            if not os.path.isdir(source):
                raise SystemExit(f"setup.py: {source} is missing; the package needs the shipped data")
            target = os.path.join(self.build_lib, "memforecast", "shipped", directory)
            for root, dirs, files in os.walk(source):
                dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not d.endswith(".parts"))
                for name in sorted(files):
                    if name.endswith(endings):
                        destination = os.path.join(target, os.path.relpath(root, source), name)
                        os.makedirs(os.path.dirname(destination), exist_ok=True)
                        shutil.copyfile(os.path.join(root, name), destination)


setup(cmdclass={"build_py": BuildPyWithShippedData})
