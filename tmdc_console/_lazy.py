"""Lazy package attributes (PEP 562): a package names what it exports and from which submodule,
and the submodule is imported on first use. So ``tmdc-console --help`` and the small commands do
not pay for numpy, pydantic, PyBullet, pymavlink or rosbags before they need them."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: ``exports`` maps a public name to the
    submodule (relative, e.g. ``".controller"``) that defines it. A name that is a submodule
    itself maps to ``""``. The value is cached in the package's namespace after first use."""

    def __getattr__(name: str) -> Any:
        where = exports.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        pkg = import_module(package)
        value = import_module(f".{name}", package) if where == "" else getattr(import_module(where, package), name)
        setattr(pkg, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(exports) | set(vars(import_module(package))))

    return __getattr__, __dir__
