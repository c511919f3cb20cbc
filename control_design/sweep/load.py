"""Reading a study file (TOML, or YAML with PyYAML): every problem at once.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..exceptions import StudyError
from .checks import key_lines
from .spec import Study, parse_study

__all__ = ['load_study', 'validate_study']



def _read_document(path: Path) -> tuple[dict, dict[tuple, int]]:
    try:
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
    if suffix == ".toml":
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise StudyError([f"{path}: TOML syntax: {exc}"], str(path)) from None
        return doc, key_lines(text)
    if suffix in (".yaml", ".yml"):
        return _read_yaml(path, text)
    raise StudyError([f"{path}: a study file must be .toml (or .yaml/.yml)"], str(path))


def _read_yaml(path: Path, text: str) -> tuple[dict, dict[tuple, int]]:
    try:
        import yaml
    except ImportError:
        raise StudyError([f"{path}: YAML study files need PyYAML (pip install pyyaml)"],
                         str(path)) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StudyError([f"{path}: YAML syntax: {exc}".replace("\n", " ")],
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


def validate_study(path) -> list[str]:
    """Problems of a study file (empty if it is valid), each with file, line and key.

    Checks the document only; missing record files are found by
    :meth:`Study.load_records` (and :func:`run_study`).
    """
    path = Path(path)
    try:
        doc, lines = _read_document(path)
    except StudyError as exc:
        return exc.problems
    problems, _ = parse_study(doc, str(path), lines, path.parent)
    return problems


def load_study(path) -> Study:
    """Read and validate a study file (TOML; YAML if PyYAML is installed).

    Raises
    ------
    StudyError
        Listing every problem with file, line and key.
    """
    path = Path(path)
    doc, lines = _read_document(path)
    return Study.from_dict(doc, source=str(path), base_dir=path.parent.resolve(),
                           lines=lines)
