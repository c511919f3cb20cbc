"""FMI 2.0 co-simulation components of the HP-AMD toolbox (see issue: controller
and structure FMUs built with pythonfmu, hosts fmpy, FMU container, libcosim)."""

__all__: list[str] = []
