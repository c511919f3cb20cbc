"""The toolbox's errors (bad input is a ``ValueError`` naming the parameter)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["GainConvergenceError", "ProblemsError", "StudyError", "BuildingFileError",
           "extra_hint", "OPTIONAL_MODULES", "missing_extra_message"]

#: The optional modules the toolbox imports, and the extra that installs each.
OPTIONAL_MODULES = {"pythonfmu3": "fmi3", "pandas": "pandas", "dask": "study",
                    "distributed": "study", "fmu_manipulation_toolbox": "hosts",
                    "libcosimpy": "hosts", "ecospy": "hosts", "ziglang": "native",
                    "elftools": "native"}


def extra_hint(extra: str) -> str:
    """How to install the optional extra ``extra`` (hpamd is installed from its repository).

    Parameters
    ----------
    extra : str
        Name of the optional extra, e.g. ``"pandas"``.

    Returns
    -------
    str
        The instruction to show the user.
    """
    return (f"install the toolbox's '{extra}' extra (pip install '.[{extra}]' in a clone "
            f"of the repository, or 'hpamd[{extra}] @ git+<repository URL>')")


def missing_extra_message(exc: ImportError) -> str | None:
    """One line naming the extra that installs the module ``exc`` did not find.

    Parameters
    ----------
    exc : ImportError
        From an import of an optional module.

    Returns
    -------
    str or None
        None if the missing module is not one of :data:`OPTIONAL_MODULES`.
    """
    top = (getattr(exc, "name", None) or "").split(".")[0]
    extra = OPTIONAL_MODULES.get(top)
    if extra is None:
        return None
    return f"this needs the optional module {top!r}: {extra_hint(extra)}"


class GainConvergenceError(RuntimeError):
    """The iteration of section 3.3 did not meet its tolerance.

    Parameters
    ----------
    iterations : int
        Iterations performed (also an attribute).
    last_change : float
        Relative change of the gain in the last iteration (also an attribute).
    tol : float
        The tolerance it did not meet.
    """

    def __init__(self, iterations: int, last_change: float, tol: float) -> None:
        self.iterations = iterations
        self.last_change = last_change
        super().__init__(
            f"gain iteration did not converge in {iterations} iterations: last "
            f"relative change {last_change:.3g} > tol {tol:.3g} (try a smaller "
            f"step factor lam, a larger max_iter or a larger R)"
        )


class ProblemsError(ValueError):
    """A file (or its in-memory description) with problems, all of them reported.

    Attributes
    ----------
    problems : list of str
        One entry per problem, each naming the file, line and key where known.

    Parameters
    ----------
    problems : sequence of str
        The problems, each naming the file, line and key where known.
    source : str, optional
        The file (or description) they were found in, named in the message.
    """

    #: The noun of the message: "invalid <what> <source>: a; b".
    what = "input"

    def __init__(self, problems: Sequence[str], source: str | None = None) -> None:
        self.problems = list(problems)
        super().__init__(f"invalid {self._head(source)}: " + "; ".join(self.problems))

    def _head(self, source: str | None) -> str:
        return f"{self.what} {source}" if source else self.what


class StudyError(ProblemsError):
    """A study file (or study description) with problems."""

    what = "study"


class BuildingFileError(ProblemsError):
    """A structure file (or structure mapping) with problems."""

    what = "structure"

    def _head(self, source: str | None) -> str:
        # Each problem names its file already.
        return "structure file" if source else "structure"
