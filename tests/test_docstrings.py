"""Numpydoc of the public API, checked in the manner of python-control's docstrings_test.py.

Every public function and class (its constructor) of the flat API
(``control_design.__all__``) and of the response modules documents every
parameter of its signature under ``Parameters`` (a dataclass its fields
under ``Attributes``), and documents no parameter the signature does not have.
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

import control_design as cd

#: Modules whose every public name is checked, besides the flat API.
MODULES = ("histories", "response", "response_data", "intersample", "lifted", "loop_systems",
           "multirate", "threads", "lazy", "deprecation", "records", "ground_motion", "laws",
           "saturation", "saturation_loop")


def _public():
    seen = {}
    for name in cd.__all__:
        seen.setdefault(f"control_design.{name}", getattr(cd, name))
    for module in MODULES:
        mod = importlib.import_module(f"control_design.{module}")
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                seen.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    unique, ids = {}, set()
    for key, value in seen.items():  # one entry per object (the flat name first)
        if (inspect.isfunction(value) or inspect.isclass(value)) and id(value) not in ids:
            ids.add(id(value))
            unique[key] = value
    return unique


PUBLIC = _public()
_HEADER = re.compile(r"^(?P<names>\*{0,2}[A-Za-z_][\w]*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)"
                     r"(?:\s*:.*)?$")


def documented_parameters(doc: str, heading: str = "Parameters") -> list[str] | None:
    """The names under a numpydoc ``heading`` (None: no such section)."""
    lines = inspect.cleandoc(doc).splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.strip() == heading and set(lines[i + 1].strip()) == {"-"}:
            names = []
            for entry in lines[i + 2:]:
                if entry and not entry.startswith(" "):
                    if set(entry.strip()) == {"-"}:  # the next section's underline
                        names.pop()  # its heading was read as a name
                        break
                    m = _HEADER.match(entry.strip())
                    if m is None:
                        break
                    names += [n.strip() for n in m.group("names").split(",")]
            return names
    return None


def _signature_names(obj) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        out.append(prefix + p.name)
    return out


def _doc_of(obj) -> str:
    if inspect.isclass(obj):
        own = obj.__dict__.get("__init__")
        init_doc = own.__doc__ if own is not None and own.__doc__ else ""
        return (obj.__doc__ or "") + "\n" + init_doc
    return obj.__doc__ or ""


def test_the_walk_finds_the_public_api():
    assert len(PUBLIC) > 60
    assert "control_design.simulate" in PUBLIC and "control_design.lifted.recursion" in PUBLIC


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_every_parameter_is_documented(name):
    obj = PUBLIC[name]
    params = _signature_names(obj)
    if inspect.isclass(obj) and "__init__" not in vars(obj) and not hasattr(
            obj, "__dataclass_fields__"):
        params = []  # the constructor of a base class, documented there
    doc = _doc_of(obj)
    assert doc.strip(), f"{name}: no docstring"
    documented = documented_parameters(doc)
    if documented is None and hasattr(obj, "__dataclass_fields__"):
        documented = documented_parameters(doc, "Attributes")  # a dataclass's fields
    if not params:
        return
    assert documented is not None, f"{name}: no Parameters section for {params}"
    missing = [p for p in params if p.lstrip("*") not in {d.lstrip("*") for d in documented}]
    extra = [d for d in documented if d.lstrip("*") not in {p.lstrip("*") for p in params}]
    assert missing == [] and extra == [], f"{name}: missing {missing}, not in signature {extra}"
