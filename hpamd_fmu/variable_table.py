"""The variable layout of every native FMU model, defined once.

A model's variables are a sequence of *groups*: each group is a run of
consecutive value references of one type, causality and variability, as
many as a product of the model's dimensions (the controller's sensors r and
forces k, the structure's AMDs and outputs, ...).  From this table

* :mod:`hpamd_fmu.interface` numbers the variables of each build
  (:func:`layout`: the value references of each group for the build's
  dimensions) and gives them names, descriptions and units;
* the C instance layer (``hpamd_fmu/c/hpamd_instance.c``) finds the group and
  index of a value reference and applies the rules of its causality and
  variability, from the C form of the same table, ``hpamd_variables.h`` and
  ``hpamd_variables.c``, written by :func:`c_files`
  (``python -m hpamd_fmu.variable_table`` rewrites them; a test checks that
  the files in the repository are the ones this table gives).

Adding a model: one entry in :data:`MODELS` (its dimensions and groups), its
C model file (``hpamd_<name>.c``, see the comment at the top of
``hpamd_instance.c``) and its names in :mod:`hpamd_fmu.interface`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Group", "ModelLayout", "MODELS", "model_layout", "layout", "group_counts",
           "numbered", "c_files", "C_HEADER", "C_SOURCE"]

C_HEADER = "hpamd_variables.h"
C_SOURCE = "hpamd_variables.c"

_TYPES = ("Real", "Boolean", "String")
_CAUSALITIES = ("input", "output", "parameter")
_VARIABILITIES = ("continuous", "discrete", "tunable", "fixed")


@dataclass(frozen=True)
class Group:
    """A run of value references: ``factor`` times the product of ``dims`` variables.

    Attributes
    ----------
    key : str
        The group's name (upper case; the C enumerator ``HPAMD_<PREFIX>_<key>``).
    type : str
        The FMI type of its variables: ``"Real"``, ``"Boolean"`` or ``"String"``.
    causality : str
        ``"input"``, ``"output"`` or ``"parameter"``.
    variability : str
        ``"continuous"``, ``"discrete"``, ``"tunable"`` or ``"fixed"``.
    dims : tuple of str
        The model dimensions whose product counts the variables (none: one).
    factor : int
        A further multiplier of that product (4: a 2x2 block per entry).
    """

    key: str
    type: str
    causality: str
    variability: str
    dims: tuple[str, ...] = ()
    factor: int = 1

    def count(self, dims: dict[str, int]) -> int:
        """The number of variables of the group.

        Parameters
        ----------
        dims : dict of str to int
            The model's dimensions (every one of :attr:`dims` among them).

        Returns
        -------
        int
            ``factor`` times the product of the group's dimensions.
        """
        n = self.factor
        for d in self.dims:
            n *= int(dims[d])
        return n


@dataclass(frozen=True)
class ModelLayout:
    """A model: its identifier, C prefix, dimensions and groups in value-reference order.

    Attributes
    ----------
    model : str
        The FMU model identifier (``"HPAMDController"``, ...).
    prefix : str
        The prefix of its C names (``HPAMD_<prefix>_...``).
    dims : tuple of str
        The names of its dimensions, in the order of the C enumeration.
    groups : tuple of Group
        Its groups, in value-reference order.
    """

    model: str
    prefix: str
    dims: tuple[str, ...]
    groups: tuple[Group, ...]


def _real(key, causality, variability, *dims, factor=1):
    return Group(key, "Real", causality, variability, tuple(dims), factor)


#: Every native model's layout.  Value references run through the groups in
#: this order; the paper's pair keeps the value references of earlier versions.
MODELS: tuple[ModelLayout, ...] = (
    ModelLayout("HPAMDController", "CONTROLLER", ("sensors", "forces"), (
        _real("SENSOR", "input", "continuous", "sensors"),
        _real("FORCE", "output", "discrete", "forces"),
        _real("GAIN", "parameter", "tunable", "forces", "sensors"),
        _real("FORCE_LIMIT", "parameter", "tunable", "forces"),
        _real("COMMAND_GAIN", "parameter", "tunable", "forces", "forces", factor=4),
        _real("DT", "parameter", "fixed"),
        _real("DELAY", "parameter", "fixed"),
        _real("STEP", "parameter", "fixed"),
    )),
    ModelLayout("HPAMDStructure", "STRUCTURE", ("amds", "outputs", "sensed", "storeys"), (
        _real("FORCE", "input", "continuous", "amds"),
        _real("GROUND", "input", "continuous"),
        _real("OUTPUT", "output", "continuous", "outputs"),
        _real("ALPHA", "parameter", "fixed", "amds"),
        _real("MASS", "parameter", "fixed", "amds"),
        Group("COUPLING", "String", "parameter", "fixed", ("amds",)),
        Group("END_STOPS", "Boolean", "parameter", "fixed"),
        _real("STROKE_LIMIT", "parameter", "fixed", "amds"),
        _real("SENSED", "output", "continuous", "sensed"),
        # Hysteretic storeys only (none for a linear building).
        _real("STOREY_FORCE", "output", "continuous", "storeys"),
        _real("DUCTILITY", "output", "continuous", "storeys"),
        _real("HYSTERETIC_ENERGY", "output", "continuous", "storeys"),
    )),
    ModelLayout("HPAMDGroundMotion", "GROUND_MOTION", ("samples",), (
        _real("OUTPUT", "output", "discrete"),
        _real("SCALE", "parameter", "tunable"),
    )),
)

for _m in MODELS:
    for _g in _m.groups:
        assert _g.type in _TYPES and _g.causality in _CAUSALITIES, _g
        assert _g.variability in _VARIABILITIES and set(_g.dims) <= set(_m.dims), _g


def model_layout(model: str) -> ModelLayout:
    """The layout of ``model``.

    Parameters
    ----------
    model : str
        The model identifier, one of :data:`MODELS`.

    Returns
    -------
    ModelLayout
        Its entry in :data:`MODELS`.

    Raises
    ------
    ValueError
        If no model has that identifier.
    """
    for m in MODELS:
        if m.model == model:
            return m
    raise ValueError(f"model must be one of {', '.join(m.model for m in MODELS)}, "
                     f"got {model!r}")


def group_counts(model: str, dims: dict[str, int]) -> dict[str, int]:
    """The number of variables of each group of ``model`` for ``dims``.

    Parameters
    ----------
    model : str
        The model identifier, one of :data:`MODELS`.
    dims : dict of str to int
        The build's value of every dimension of the model.

    Returns
    -------
    dict of str to int
        The variable count of each group, by group key.

    Raises
    ------
    ValueError
        If a dimension of the model is missing from ``dims``.
    """
    m = model_layout(model)
    missing = [d for d in m.dims if d not in dims]
    if missing:
        raise ValueError(f"{model}: dimensions {', '.join(missing)} missing")
    return {g.key: g.count(dims) for g in m.groups}


def layout(model: str, dims: dict[str, int]) -> list[tuple[Group, int, int]]:
    """(group, first value reference, count) of every group of ``model`` for ``dims``.

    Parameters
    ----------
    model : str
        The model identifier, one of :data:`MODELS`.
    dims : dict of str to int
        The build's value of every dimension of the model.

    Returns
    -------
    list of (Group, int, int)
        Each group in value-reference order, its first value reference and
        its variable count.
    """
    out, vr = [], 0
    m = model_layout(model)
    for g in m.groups:
        n = g.count({d: dims[d] for d in m.dims})
        out.append((g, vr, n))
        vr += n
    return out


def numbered(model: str, dims: dict[str, int], entries: dict[str, list]) -> list:
    """The variables of ``model``: ``entries[group key]`` numbered in table order.

    Parameters
    ----------
    model : str
        The model identifier, one of :data:`MODELS`.
    dims : dict of str to int
        The build's value of every dimension of the model.
    entries : dict of str to list
        For each group key, one ``(name, description, unit)`` per variable.

    Returns
    -------
    list of hpamd_fmu.interface.Variable
        The variables with the value reference, type, causality and
        variability of their group.

    Raises
    ------
    ValueError
        If a group is given more or fewer entries than it has variables.
    """
    from .interface import Variable

    out = []
    for group, first, count in layout(model, dims):
        got = entries.get(group.key, [])
        if len(got) != count:
            raise ValueError(f"{model}: group {group.key} has {count} variables for "
                             f"{dims}, {len(got)} were named")
        for i, (name, description, unit) in enumerate(got):
            out.append(Variable(name, first + i, group.type, group.causality,
                                group.variability, description, unit))
    return out


def _c_enum(name: str) -> str:
    return "HPAMD_" + name.upper()


def c_files() -> dict[str, str]:
    """The C form of :data:`MODELS`: ``hpamd_variables.h`` and ``hpamd_variables.c``."""
    note = ("/* Written by `python -m hpamd_fmu.variable_table` from hpamd_fmu/variable_table.py"
            " (the\n * one definition of the variable layout): do not edit. */\n")
    h = [note, "#ifndef HPAMD_VARIABLES_H", "#define HPAMD_VARIABLES_H", "",
         '#include "hpamd_core.h"', ""]
    c = [note, f'#include "{C_HEADER}"', ""]
    for m in MODELS:
        p = m.prefix
        h.append(f"/* {m.model}: dimensions, then groups in value-reference order. */")
        h.append("enum { " + ", ".join(f"HPAMD_{p}_DIM_{d.upper()}" for d in m.dims)
                 + f", HPAMD_{p}_NDIMS }};")
        h.append("enum { " + ", ".join(f"HPAMD_{p}_{g.key}" for g in m.groups)
                 + f", HPAMD_{p}_NGROUPS }};")
        h.append(f"extern const hpamd_layout hpamd_{p.lower()}_layout;")
        h.append("")
        c.append(f"static const hpamd_group {p.lower()}_groups[HPAMD_{p}_NGROUPS] = {{")
        for g in m.groups:
            dims = [f"HPAMD_{p}_DIM_{d.upper()}" for d in g.dims] + ["-1"] * (2 - len(g.dims))
            c.append(f'    {{"{g.key.lower()}", {_c_enum(g.type)}, {_c_enum(g.causality)}, '
                     f"{_c_enum(g.variability)}, {g.factor}, {{{dims[0]}, {dims[1]}}}}},")
        c.append("};")
        c.append(f"const hpamd_layout hpamd_{p.lower()}_layout = "
                 f"{{HPAMD_{p}_NDIMS, HPAMD_{p}_NGROUPS, {p.lower()}_groups}};")
        c.append("")
    assert all(len(g.dims) <= 2 for m in MODELS for g in m.groups)
    h += ["#endif", ""]
    return {C_HEADER: "\n".join(h), C_SOURCE: "\n".join(c)}


def main() -> int:
    folder = Path(__file__).with_name("c")
    for name, text in c_files().items():
        (folder / name).write_text(text, encoding="utf-8")
        print(f"wrote {folder / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
