"""Former public names, still importable for one release with a ``DeprecationWarning``."""

from __future__ import annotations

import warnings
from collections.abc import Callable

__all__ = ["renamed"]


def renamed(module: str, names: dict[str, tuple[object, str]],
            loaders: dict[str, tuple[Callable[[], object], str]] | None = None
            ) -> Callable[[str], object]:
    """A module ``__getattr__`` (PEP 562) that serves former names of ``module``.

    Parameters
    ----------
    module : str
        The module's ``__name__``.
    names : dict of str -> (object, str)
        Former name -> (the object now meant, how to spell it now).
    loaders : dict of str -> (callable, str), optional
        The same for objects of modules that load python-control: a callable
        that returns the object on first use.

    Returns
    -------
    callable
        ``__getattr__(name)``: the object, after a ``DeprecationWarning`` that
        names the replacement; ``AttributeError`` for any other name.
    """
    def __getattr__(name: str) -> object:
        if name in names:
            value, now = names[name]
        elif loaders and name in loaders:
            load, now = loaders[name]
            value = load()
        else:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} is deprecated and will be removed in the next "
                      f"release; use {now}", DeprecationWarning, stacklevel=2)
        return value

    return __getattr__
