"""The simulator's per-step modules and the recorder, compiled or not: one source, two ways to run it.

The modules in :data:`MODULES` are plain Python written in Cython's "pure Python" mode: the
same file runs as Python, or -- built by ``pip install`` (see ``setup.py``) -- as a C extension
next to it, which Python's import system prefers. There is no second copy of any law: the C
code is generated from the Python source. ``TMDC_PURE_PYTHON=1`` in the environment (or
:func:`use_pure_python` before the first import) loads the Python sources even where the
extensions exist, so the test suite can fly both paths and compare them. An extension older
than its source (the source was edited after the last ``pip install -e .``) is never run: its
Python source is, with a warning to rebuild -- a stale binary would be a second, drifted copy.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

#: modules with a compiled twin (same source); see setup.py
MODULES = (
    "tmdc_console.plants.dynamics",
    "tmdc_console.estimation.ekf",
    "tmdc_console.estimation.sensors",
    "tmdc_console.core.filters",
    "tmdc_console.core.pid",
    "tmdc_console.core.tmaf",
    "tmdc_console.core.schedule",
    "tmdc_console.core.attitude",
    "tmdc_console.core.controller",
    "tmdc_console.recording.packing",
    "tmdc_console.recording.writer",
    "tmdc_console.recording.mcapfile",
)

_ROOT = Path(__file__).resolve().parent.parent


class _PureFinder(importlib.abc.MetaPathFinder):
    """Finds the ``.py`` source of :data:`MODULES` (or of those in ``only``) before the extension
    finder does."""

    def __init__(self, only: frozenset[str] | None = None) -> None:
        self.only = only

    def find_spec(
        self, name: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if name not in MODULES or (self.only is not None and name not in self.only):
            return None
        src = _ROOT / (name.replace(".", "/") + ".py")
        return importlib.util.spec_from_file_location(name, src, loader=importlib.machinery.SourceFileLoader(name, str(src)))


def use_pure_python() -> None:
    """Load the Python sources of :data:`MODULES` from now on (call before they are imported)."""
    loaded = [m for m in MODULES if m in sys.modules and is_compiled(sys.modules[m])]
    if loaded:
        raise RuntimeError(f"already imported compiled: {', '.join(loaded)}; call use_pure_python() first")
    if not any(isinstance(f, _PureFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _PureFinder())


def stale_extensions() -> list[str]:
    """Modules of :data:`MODULES` whose built extension is older than their source."""
    out = []
    for name in MODULES:
        src = _ROOT / (name.replace(".", "/") + ".py")
        built = [p for suffix in importlib.machinery.EXTENSION_SUFFIXES if (p := src.with_suffix(suffix)).exists()]
        if src.exists() and built and min(p.stat().st_mtime for p in built) < src.stat().st_mtime:
            out.append(name)
    return out


def honour_environment() -> None:
    """``TMDC_PURE_PYTHON=1``: run the Python sources; and never a stale extension (called by the
    packages that hold MODULES)."""
    if os.environ.get("TMDC_PURE_PYTHON", "") not in ("", "0"):
        use_pure_python()
        return
    stale = stale_extensions()
    if stale and not any(isinstance(f, _PureFinder) for f in sys.meta_path):
        warnings.warn(
            f"compiled {', '.join(stale)} is older than its source: running the Python source (rebuild with `pip install -e .`)",
            stacklevel=2,
        )
        sys.meta_path.insert(0, _PureFinder(frozenset(stale)))


def is_compiled(module: object) -> bool:
    """True if ``module`` was loaded from a C extension."""
    return not str(getattr(module, "__file__", "")).endswith(".py")


def status() -> dict[str, bool]:
    """Each module of :data:`MODULES` -> whether the compiled extension is what runs."""
    out = {}
    for name in MODULES:
        out[name] = is_compiled(importlib.import_module(name))
    return out
