"""FMI 2.0 co-simulation components of the HP-AMD toolbox.

* :mod:`hpamd_fmu.controller`: the controller slave (sampled, delayed,
  saturated law; its FMU state holds the commands in flight);
* :mod:`hpamd_fmu.structure`: the structure slave (exact zero-order hold per
  communication step, numpy only at run time);
* :mod:`hpamd_fmu.build`: builds both FMUs from a design (``hpamd fmu build``);
* :mod:`hpamd_fmu.hosts`: co-simulation hosts (fmpy master, FMU container,
  libcosim) returning the same :class:`~hpamd_fmu.hosts.CosimResult`;
* :mod:`hpamd_fmu.cli`: ``hpamd fmu build`` and ``hpamd cosim``.

See docs/FMU.md.
"""

__all__: list[str] = []
