"""Reading a study file (TOML, or YAML with PyYAML): every problem at once.

The file is checked against the work limits before it is parsed (its size,
the nesting of its arrays and tables) and a YAML file's aliases are counted
expanded before anything is built from it, so that a hostile or mistaken file
is refused in a moment (docs/WORK_LIMITS.md).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..exceptions import StudyError
from ..source_lines import toml_key_lines
from ..work_limits import LIMITS, limit
from .parse import parse_study
from .spec import Study

__all__ = ['load_study', 'validate_study']



def _nesting(text: str) -> tuple[int, int]:
    """(deepest nesting of [ and { outside strings and comments, its line).

    Written by hand: neither tomllib nor PyYAML bounds the depth, and both
    recurse per level.  Quotes follow TOML ('...', "..." with escapes and
    their triple forms), which YAML's flow style shares.
    """
    depth = deepest = 0
    line = deepest_line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "\"'":
            quote = text[i:i + 3] if text[i:i + 3] in ('"""', "'''") else c
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if text[j] == "\\" and c == '"':
                    j += 1
                elif text[j] == "\n":
                    line += 1
                    if len(quote) == 1:
                        break  # an unterminated one-line string: the parser says so
                j += 1
            i = j + len(quote)
            continue
        elif c in "[{":
            depth += 1
            if depth > deepest:
                deepest, deepest_line = depth, line
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return deepest, deepest_line


def _check_limits(path: Path, size: int, text: str | None) -> None:
    if text is None:
        max_kb = limit("study_kb")
        if size > max_kb * 1024:
            raise StudyError([f"{path}: {size / 1024:.0f} KB, over the limit of {max_kb:g} KB "
                              f"for a study file ({LIMITS['study_kb'].raise_hint()})"],
                             str(path))
        return
    depth, line = _nesting(text)
    max_depth = limit("nesting")
    if depth > max_depth:
        raise StudyError([f"{path}, line {line}: arrays and tables nest {depth} deep, over "
                          f"the limit of {max_depth:g} levels "
                          f"({LIMITS['nesting'].raise_hint()})"], str(path))


def _read_document(path: Path) -> tuple[dict, dict[tuple, int]]:
    try:
        size = path.stat().st_size
        _check_limits(path, size, None)
        raw = path.read_bytes()
    except FileNotFoundError:
        raise StudyError([f"{path}: no such file"], str(path)) from None
    except OSError as exc:
        raise StudyError([f"{path}: {exc.strerror or exc}"], str(path)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError([f"{path}: not UTF-8 text (byte {exc.start})"], str(path)) from None
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml"):
        raise StudyError([f"{path}: a study file must be .toml (or .yaml/.yml)"], str(path))
    _check_limits(path, len(raw), text)
    try:
        if suffix == ".toml":
            try:
                doc = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise StudyError([f"{path}: TOML syntax: {exc}"], str(path)) from None
            return doc, toml_key_lines(text)
        return _read_yaml(path, text)
    except RecursionError:  # nesting the bracket count cannot see (YAML indentation)
        raise StudyError([f"{path}: nested too deeply to parse (limit of "
                          f"{limit('nesting'):g} levels)"], str(path)) from None


def _expanded_size(root, bound: int) -> int:
    """Nodes of a composed YAML document with every alias expanded, counted up to ``bound``.

    Aliases share nodes, so each node's expanded size is computed once (the
    count is linear in the file); a recursive alias counts as unbounded.
    """
    import yaml

    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            return bound + 1
        active.add(key)
        total = 1
        if isinstance(node, yaml.MappingNode):
            children = [c for pair in node.value for c in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        else:
            children = []
        for child in children:
            total = min(bound + 1, total + size(child))
        active.discard(key)
        sizes[key] = total
        return total

    return size(root)


def _read_yaml(path: Path, text: str) -> tuple[dict, dict[tuple, int]]:
    try:
        import yaml
    except ImportError:
        raise StudyError([f"{path}: YAML study files need PyYAML (pip install pyyaml)"],
                         str(path)) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        if node is not None:
            bound = int(limit("yaml_nodes"))
            nodes = _expanded_size(node, bound)
            if nodes > bound:
                raise StudyError([f"{path}: with its aliases expanded the document has over "
                                  f"{bound} nodes, the limit for a YAML study file "
                                  f"({LIMITS['yaml_nodes'].raise_hint()})"], str(path))
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StudyError([f"{path}: YAML syntax: {' '.join(str(exc).split())}"],
                         str(path)) from None
    lines: dict[tuple, int] = {}

    def walk(n, prefix):
        if isinstance(n, yaml.MappingNode):
            for k, v in n.value:
                key = prefix + (k.value,)
                lines.setdefault(key, k.start_mark.line + 1)
                walk(v, key)
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                lines.setdefault(prefix + (i,), v.start_mark.line + 1)
                walk(v, prefix + (i,))

    if node is not None:
        walk(node, ())
    return doc if doc is not None else {}, lines


def _with_structure(path: Path, doc, structure) -> object:
    """The document with ``[grid] building = [structure]`` (a study of that building)."""
    if structure is None or not isinstance(doc, dict) or not isinstance(doc.get("grid"), dict):
        return doc
    if "building" in doc["grid"]:
        raise StudyError([f"{path}: structure {structure}: the study's [grid] names its "
                          f"buildings already"], str(path))
    return doc | {"grid": doc["grid"] | {"building": [str(Path(structure).resolve())]}}


def validate_study(path, max_cases: int | None = None, structure=None) -> list[str]:
    """Problems of a study file (empty if it is valid), each with file, line and key.

    Checks the document only; missing record files are found by
    :meth:`Study.load_records` (and :func:`run_study`).  ``structure``: as
    for :func:`load_study`.

    Parameters
    ----------
    path : str or os.PathLike
        The study file.
    max_cases : int, optional
        Most cases allowed.
    structure : str or os.PathLike, optional
        A structure file, the building of a grid that names none.

    Returns
    -------
    list of str
        One entry per problem.
    """
    path = Path(path)
    try:
        doc, lines = _read_document(path)
        doc = _with_structure(path, doc, structure)
    except StudyError as exc:
        return exc.problems
    problems, _ = parse_study(doc, str(path), lines, path.parent, max_cases)
    return problems


def load_study(path, max_cases: int | None = None, structure=None) -> Study:
    """Read and validate a study file (TOML; YAML if PyYAML is installed).

    ``max_cases`` bounds the study's cases (default: the ``cases`` work
    limit, docs/WORK_LIMITS.md).  ``structure``, a structure file, is the
    study's building when its ``[grid]`` names none (docs/BUILDINGS.md).

    Parameters
    ----------
    path : str or os.PathLike
        The study file.
    max_cases : int, optional
        Most cases allowed.
    structure : str or os.PathLike, optional
        A structure file, the building of a grid that names none.

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        Listing every problem with file, line and key.
    """
    path = Path(path)
    doc, lines = _read_document(path)
    return Study.from_dict(_with_structure(path, doc, structure), source=str(path),
                           base_dir=path.parent.resolve(), lines=lines, max_cases=max_cases)
