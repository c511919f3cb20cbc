"""Names of a package that load on first use, read from the package's stub (``__init__.pyi``).

The stub lists each public name once, as ``from .module import name``:
static tools read it as the package's interface, and :func:`attach_stub`
turns it into the package's ``__getattr__`` (PEP 562), ``__dir__`` and
``__all__`` (after scientific-python's ``lazy_loader.attach_stub``, which
does the same; written here because the toolbox takes no dependency for a
dozen lines).  Importing one submodule, e.g. ``control_design.metrics`` from
an FMU host, then does not load python-control with all the others.
"""

from __future__ import annotations

import ast
import importlib
from collections.abc import Callable
from pathlib import Path

__all__ = ["attach_stub"]


def _stub_names(stub: Path) -> dict[str, tuple[int, str]]:
    """``name -> (level, module)`` of every ``from .module import name`` of ``stub``."""
    names: dict[str, tuple[int, str]] = {}
    for node in ast.parse(stub.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.ImportFrom) and node.level:
            for alias in node.names:
                names[alias.asname or alias.name] = (node.level, node.module or "")
    return names


def attach_stub(package: str, init_file: str) -> tuple[Callable, Callable, list[str]]:
    """``(__getattr__, __dir__, __all__)`` of ``package`` from the stub beside ``init_file``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    init_file : str
        Its ``__file__``; the stub is the ``.pyi`` of the same name.

    Returns
    -------
    tuple
        ``__getattr__`` (imports the name's module on first use and keeps
        the value in the package's namespace), ``__dir__`` and ``__all__``
        (the stub's names, in its order).
    """
    names = _stub_names(Path(init_file).with_suffix(".pyi"))
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name: str):
        try:
            level, module = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        base = package.rsplit(".", level - 1)[0] if level > 1 else package
        value = getattr(importlib.import_module(f"{base}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__, list(names)
