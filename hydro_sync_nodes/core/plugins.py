"""Registries of laws, plants and metrics: the built-in ones and those other packages declare.

A pip-installed package adds items through entry points, one per item, in the groups of
:data:`GROUPS`; for example, in its ``pyproject.toml``::

    [project.entry-points."hydro_sync_nodes.controllers"]
    example_pd = "hydro_sync_example_law:ExamplePdController"

A registry reads its group the first time it is asked for anything, in every process (so each
node process finds the same plugins), and then holds each item under its declared name. Rules:

- A name taken twice (by a built-in and a plugin, or by two plugins) is a one-line ConfigError
  naming both packages, raised on every use of that registry: which one ran would be a guess.
- A plugin that fails to import, or is not an item of the group's kind, is left out; the other
  items work. :attr:`Registry.failures` holds one line per such entry point (the CLI prints them
  as warnings), and asking for that name raises a ConfigError with the line.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from importlib import metadata
from typing import Any, Generic, TypeVar

from .errors import ConfigError, did_you_mean

__all__ = ['BUILTIN_PACKAGE', 'FAILURE_HOOKS', 'GROUPS', 'Registry']

BUILTIN_PACKAGE = 'hydro_sync_nodes'
GROUPS = {'controller': 'hydro_sync_nodes.controllers', 'plant': 'hydro_sync_nodes.plants',
          'metric': 'hydro_sync_nodes.metrics'}
"""Entry-point group of each kind of item."""

FAILURE_HOOKS: list[Callable[[str], None]] = []
"""Called with each plugin failure line as it is found (the CLI prints them as warnings)."""

T = TypeVar('T')


class Registry(Mapping[str, T], Generic[T]):
    """Name -> item of one kind (a read-only mapping), built-in items first, then the entry points.

    Args:
        kind: ``'controller'``, ``'plant'`` or ``'metric'`` (a key of :data:`GROUPS`).
        name_of: the item's registered name (its ``name`` or ``kind`` attribute).
        check: an error text for an object that is not an item of this kind, None for a valid one.
    """

    def __init__(self, kind: str, name_of: Callable[[T], str], check: Callable[[Any], str | None]) -> None:
        self.kind, self.group = kind, GROUPS[kind]
        self._name_of, self._check = name_of, check
        self._items: dict[str, T] = {}
        self._packages: dict[str, str] = {}
        self._loaded = False
        self._clash: str | None = None
        self.failures: dict[str, str] = {}
        """Registered name (the entry point's) -> one line saying why that plugin is left out."""

    def register(self, item: T, package: str = BUILTIN_PACKAGE) -> T:
        """Add ``item`` under its name; ``package`` is the distribution it comes from.

        Raises:
            ConfigError: the name is taken by another item (the message names both packages).
        """
        name = self._name_of(item)
        if name in self._items and self._items[name] is not item:
            raise ConfigError(f'{self.kind} name {name!r} of package {package} clashes with the one of package '
                              f'{self._packages[name]}; uninstall or rename one of them')
        self._items[name] = item
        self._packages[name] = package
        return item

    def package(self, name: str) -> str:
        """The distribution that registered ``name``."""
        self._load()
        return self._packages[name]

    def builtin(self) -> tuple[str, ...]:
        """Names registered by this package itself, in registration order."""
        return tuple(n for n, p in self._packages.items() if p == BUILTIN_PACKAGE)

    def lookup(self, name: Any) -> T:
        """The item ``name``; ConfigError (one line) for an unknown or broken name."""
        self._load()
        if isinstance(name, str) and name in self._items:
            return self._items[name]
        if name in self.failures:
            raise ConfigError(self.failures[name])
        raise ConfigError(f'unknown {self.kind} {name!r}{did_you_mean(str(name), self._items)}; '
                          f'expected one of {sorted(self._items)}')

    def _load(self) -> None:
        if self._clash:
            raise ConfigError(self._clash)
        if self._loaded:
            return
        self._loaded = True
        seen: set[tuple[str, str]] = set()
        for ep in sorted(metadata.entry_points(group=self.group), key=lambda e: (e.name, e.value)):
            package = ep.dist.name if ep.dist is not None else ep.value.partition(':')[0].partition('.')[0]
            if (ep.name, ep.value) in seen:  # the same distribution found twice on sys.path
                continue
            seen.add((ep.name, ep.value))
            where = f'entry point {ep.name} = {ep.value} (group {self.group}, package {package})'
            try:
                item = ep.load()
            except Exception as exc:  # noqa: BLE001 - any failure of a plugin leaves it out
                self._fail(ep.name, f'{where} failed to import: {type(exc).__name__}: {exc}')
                continue
            problem = self._check(item)
            if problem:
                self._fail(ep.name, f'{where}: {problem}')
                continue
            try:
                self.register(item, package)
            except ConfigError as exc:
                self._clash = str(exc)
                raise

    def _fail(self, name: str, line: str) -> None:
        self.failures[name] = ' '.join(line.split())
        for hook in FAILURE_HOOKS:
            hook(self.failures[name])

    def __getitem__(self, name: str) -> T:
        self._load()
        return self._items[name]

    def __iter__(self) -> Iterator[str]:
        self._load()
        return iter(self._items)

    def __len__(self) -> int:
        self._load()
        return len(self._items)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items
