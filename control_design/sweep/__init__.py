"""Parameter studies from study files: spec, checks, plan, run, results, schedulers.

The names of ``__init__.pyi`` load on first use, as in :mod:`control_design`
(:func:`control_design.lazy.attach_stub`): a Dask worker that imports
:mod:`control_design.sweep.engine` to run a chunk does not load the study
files' parsers, python-control or matplotlib.
"""

from ..lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
