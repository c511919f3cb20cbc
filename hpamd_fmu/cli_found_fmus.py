"""The FMUs of ``hpamd cosim --fmus``: checked against the design before they run."""

from __future__ import annotations

from control_design.cli.common import CLIError
from control_design.cli.hysteretic import structure_hysteresis

from .hysteretic_reference import storeys_mismatch

__all__ = ["check_found_fmus"]


def check_found_fmus(ctrl, struct, design, args, end_stops: bool,
                     stroke_limit: float) -> tuple[int, str]:
    """Check a controller and structure FMU built earlier against the command's design.

    Parameters
    ----------
    ctrl, struct : pathlib.Path
        The controller's and the structure's FMU.
    design : control_design.gain.GainDesign
        The design the co-simulation is checked against (its building, sensors, AMDs).
    args : argparse.Namespace
        The parsed command line (``--structure``, ``--fmi-version``, ``--kind``).
    end_stops : bool
        Whether the command asks for the actuator's end stops.
    stroke_limit : float
        The end stops' stroke (m), checked when they are on.

    Returns
    -------
    fmi_version : int
        The FMI version of both FMUs (2 or 3).
    kind : str
        Their kind, ``"native"`` or ``"python"``.

    Raises
    ------
    CLIError
        If the FMUs were built for another building, sensors, AMDs, limits, FMI
        version or kind than the command's, naming the option to give.
    """
    _check_structure_matches(struct, design, args, end_stops, stroke_limit)
    fmi_version = _check_version_matches(ctrl, struct, args.fmi_version)
    return fmi_version, _check_kind_matches(ctrl, struct, args.kind, fmi_version)


def _check_structure_matches(struct, design, args, end_stops: bool, stroke_limit: float) -> None:
    from fmpy import read_model_description

    from .build import design_sensors
    from .interface import fmu_interface

    hysteresis = structure_hysteresis(args)
    variables = read_model_description(str(struct)).modelVariables
    want = [v.name for v in fmu_interface(design.model, design_sensors(design),
                                          hysteretic=hysteresis is not None).structure.variables]
    # FMI 3.0 adds the independent variable ``time``.
    if [v.name for v in variables if v.causality != "independent"] != want:
        raise CLIError(f"{struct} was built for another building or other sensors; give the "
                       f"same --structure and --outputs, or build it again")
    key = None if hysteresis is None else storeys_mismatch(struct, design.model, hysteresis)
    if key is not None:
        raise CLIError(f"{struct} was built for other hysteretic storeys ({key} differs); "
                       f"give the same --structure, or build it again")
    start = {v.name: v.start for v in variables}
    si = fmu_interface(design.model, design_sensors(design)).structure
    for j, amd in enumerate(design.model.amds, 1):
        name = {q: si.amd_parameter(q, j) for q in ("alpha", "mass", "coupling")}
        built = (float(start[name["alpha"]]), float(start[name["mass"]]),
                 str(start[name["coupling"]]))
        if built != (amd.alpha, amd.mass, amd.coupling):
            of = "" if si.n_amds == 1 else f" (AMD {j})"
            raise CLIError(f"{struct} was built for {name['alpha']} = {built[0]:g}, "
                           f"{name['mass']} = {built[1]:g}, {name['coupling']} = {built[2]}"
                           f"{of}; give the same --alpha, --mass, --coupling or building file")
    stops = str(start.get("end_stops", "false")).lower() in ("true", "1")
    if stops != end_stops or (stops and float(start["stroke_limit"]) != stroke_limit):
        raise CLIError(f"{struct} was built with end_stops = {stops}; give the same "
                       f"--limits (mts244: end stops on)")


def _fmu_kind(path) -> str:
    from fmpy import read_model_description

    md = read_model_description(str(path))
    return "python" if md.coSimulation.needsExecutionTool else "native"


def _fmu_version(path) -> int:
    from fmpy import read_model_description

    return 3 if read_model_description(str(path)).fmiVersion.startswith("3") else 2


def _check_version_matches(ctrl, struct, fmi_version: int | None) -> int:
    """The FMI version of both FMUs (one version; the requested one if given)."""
    found = {path: _fmu_version(path) for path in (ctrl, struct)}
    if found[ctrl] != found[struct]:
        raise CLIError(f"{ctrl} is an FMI {found[ctrl]}.0 FMU and {struct} an FMI "
                       f"{found[struct]}.0 one; build both with the same --fmi-version")
    have = found[ctrl]
    if fmi_version is not None and have != fmi_version:
        raise CLIError(f"{ctrl} is an FMI {have}.0 FMU; give --fmi-version {have} or build "
                       f"FMI {fmi_version}.0 FMUs with 'hpamd fmu build --fmi-version "
                       f"{fmi_version}'")
    return have


def _check_kind_matches(ctrl, struct, kind: str | None, fmi_version: int = 2) -> str:
    """The kind of both FMUs (one kind; the requested one if ``kind`` is given).

    FMI 3.0: the controller's kind (the python kind's structure is native).
    """
    found = {path: _fmu_kind(path) for path in (ctrl, struct)}
    if fmi_version == 3 and found[struct] == "native":
        found[struct] = found[ctrl]
    kinds = set(found.values())
    if len(kinds) > 1:
        raise CLIError(f"{ctrl} is a {found[ctrl]} FMU and {struct} a {found[struct]} one; "
                       "build both with the same --kind")
    (have,) = kinds
    if kind is not None and have != kind:
        raise CLIError(f"{ctrl} is a {have} FMU; give --kind {have} or build the {kind} FMUs "
                       f"with 'hpamd fmu build --kind {kind}'")
    return have
