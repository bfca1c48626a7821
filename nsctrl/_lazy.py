"""Lazy package exports: ``name -> submodule`` imported on first use (PEP 562)."""

from __future__ import annotations

from importlib import import_module


def lazy(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` for a package whose names live in submodules ``exports[name]``."""

    def __getattr__(name):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(import_module(f".{module}", package), name)

    def __dir__():
        return sorted([*import_module(package).__dict__, *exports])

    return __getattr__, __dir__
