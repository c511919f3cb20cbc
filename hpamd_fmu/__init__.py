"""FMI 2.0 and 3.0 co-simulation components of the HP-AMD toolbox.

Two kinds of FMU with the same variables: native C (``hpamd_fmu/c``: one
core with the controller law, the structure's hold, the exponential, the
FMU states and the parameter checks, behind a thin FMI 2.0 layer and a thin
FMI 3.0 layer; the default) and pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0,
the controller).

* :mod:`hpamd_fmu.interface`: a model's FMU interface (variables of both
  FMUs) for any building and sensors;
* :mod:`hpamd_fmu.structure_outputs`: the structure's output map (which states
  make each output);
* :mod:`hpamd_fmu.variables`: the paper's variables of both models;
* :mod:`hpamd_fmu.structure_resource`: the structure's resource entries;
* :mod:`hpamd_fmu.model_description`: the one ``modelDescription.xml`` writer;
* :mod:`hpamd_fmu.model_description3`: its FMI 3.0 variant (same variables);
* :mod:`hpamd_fmu.resource`: the parameter file both kinds read;
* :mod:`hpamd_fmu.native_sources`: each model's C sources and the platforms;
* :mod:`hpamd_fmu.native`: compiles the C code for every platform (cached);
* :mod:`hpamd_fmu.controller_law`: the controller's law, once for both
  pythonfmu scripts (standard library only; shipped inside their FMUs);
* :mod:`hpamd_fmu.controller`: the controller slave (sampled, delayed,
  saturated law; its FMU state holds the commands in flight);
* :mod:`hpamd_fmu.controller3`: the same controller as a pythonfmu3 slave;
* :mod:`hpamd_fmu.pythonfmu3_build`: the pythonfmu3 step of an FMI 3.0 build;
* :mod:`hpamd_fmu.structure`: the structure slave (n floors, k AMDs, exact
  zero-order hold per communication step, numpy only at run time);
* :mod:`hpamd_fmu.build`: builds both FMUs from a design (``hpamd fmu build``);
* :mod:`hpamd_fmu.model_fmu`: writes one FMU of any model (binaries or script,
  resource, description) as one archive;
* :mod:`hpamd_fmu.hosts`: co-simulation hosts (fmpy master, FMU container,
  libcosim, Ecos) returning the same :class:`~hpamd_fmu.hosts.CosimResult`;
* :mod:`hpamd_fmu.cli`: ``hpamd fmu build`` and ``hpamd cosim``;
  :mod:`hpamd_fmu.cli_found_fmus` checks the FMUs of ``cosim --fmus``.

See docs/FMU.md.
"""

__all__: list[str] = []
