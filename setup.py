"""Builds the simulator's per-step modules and the recorder as C extensions (Cython, pure Python mode).

The modules listed in ``tmdc_console/compiled.py`` are plain Python; ``pip install`` (also
``pip install -e .``) compiles them with Cython next to their sources, and Python then imports
the compiled ones. Without a C compiler the build says so and the same Python sources run.
"""

from __future__ import annotations

import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext

# the same list as tmdc_console/compiled.py's MODULES (a test checks they agree)
MODULES = [
    "tmdc_console/plants/dynamics.py",
    "tmdc_console/estimation/ekf.py",
    "tmdc_console/estimation/sensors.py",
    "tmdc_console/core/filters.py",
    "tmdc_console/core/pid.py",
    "tmdc_console/core/tmaf.py",
    "tmdc_console/core/schedule.py",
    "tmdc_console/core/attitude.py",
    "tmdc_console/core/controller.py",
    "tmdc_console/recording/packing.py",
    "tmdc_console/recording/writer.py",
    "tmdc_console/recording/mcapfile.py",
]


class OptionalBuildExt(build_ext):
    """A failed compile is a warning, not a failed install: the Python sources still run."""

    def run(self) -> None:
        try:
            super().run()
        except Exception as exc:  # noqa: BLE001 - any compiler failure
            print(f"WARNING: tmdc_console's compiled modules were not built ({exc}); the Python sources run", file=sys.stderr)

    def build_extension(self, ext) -> None:  # noqa: ANN001
        try:
            super().build_extension(ext)
        except Exception as exc:  # noqa: BLE001
            print(f"WARNING: {ext.name} was not compiled ({exc}); its Python source runs", file=sys.stderr)


def extensions() -> list:
    try:
        from Cython.Build import cythonize  # noqa: PLC0415 - Cython is optional: without it the Python sources run
    except ImportError:
        print("WARNING: Cython is missing: tmdc_console's compiled modules are not built", file=sys.stderr)
        return []
    # no -ffast-math: the C code must do the float operations of the Python source, in order
    return cythonize(MODULES, language_level=3, compiler_directives={"boundscheck": False, "wraparound": False})


setup(ext_modules=extensions(), cmdclass={"build_ext": OptionalBuildExt})
