"""A package's public names, each imported from its module on first use (PEP 562).

A package whose ``__init__`` imported everything would make ``import pcss.train.config`` or
``import pcss.features.columns`` load torch or numba too; with these hooks it loads only what a
caller asks for. Usage in a package's ``__init__``::

    __getattr__, __dir__ = lazy_names(__name__, globals(), {"fit": "loop", ...})
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping


def lazy_names(package: str, namespace: dict[str, Any],
               homes: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The package's ``__getattr__`` and ``__dir__``: ``homes`` maps each name to its submodule."""

    def __getattr__(name: str) -> Any:
        if name not in homes:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{homes[name]}"), name)
        namespace[name] = value   # later lookups find it without this hook
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(homes))

    return __getattr__, __dir__
