"""Registries of plug-ins by name (proxies, control laws, primitives): adding one is adding one file.

A `Registry` is bound to a package; every module of the package is imported the first time the registry is read,
so a class that registers itself with the decorator in a new file of that package is found without any other edit.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from typing import Any


class Registry:
    """Classes by their ``name`` attribute, for one kind of plug-in living in one package.

    Args:
        kind: What is registered (``proxy``, ``controller``), for messages.
        package: The dotted name of the package whose modules hold the plug-ins.
    """

    def __init__(self, kind: str, package: str) -> None:
        self.kind, self.package = kind, package
        self._classes: dict[str, type] = {}
        self._loaded = False

    def register(self, cls: type) -> type:
        """Class decorator: registers ``cls`` under its ``name``.

        Raises:
            TypeError: the class has no ``name``.
            ValueError: another class already has that name.
        """
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"{cls.__name__} needs a class attribute 'name'")
        if name in self._classes and self._classes[name] is not cls:
            raise ValueError(f"a {self.kind} named {name!r} is already registered ({self._classes[name].__name__})")
        self._classes[name] = cls
        return cls

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            for module in pkgutil.iter_modules(sys.modules[self.package].__path__):
                importlib.import_module(f"{self.package}.{module.name}")

    def names(self) -> list[str]:
        """The registered names, sorted."""
        self._load()
        return sorted(self._classes)

    def get(self, name: str) -> type:
        """The class registered as ``name``.

        Raises:
            ValueError: no such name (the message lists the known ones).
        """
        self._load()
        try:
            return self._classes[name]
        except KeyError:
            raise ValueError(f"unknown {self.kind} {name!r}; known: {', '.join(sorted(self._classes))}") from None

    def make(self, name: str, **options: Any):
        """A new instance of the class registered as ``name``."""
        return self.get(name)(**options)
