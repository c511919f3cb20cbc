"""States and resource files that cannot lie: another build's state is refused, the
resource file is checked whole at instantiation, a state is as large as its model."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmu_support import design

import control_design as cd
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts.fmpy_master import extracted, make_callbacks
from hpamd_fmu.resource import RESOURCE_FILE, checksum


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    alpha2 = cd.design_controller(cd.HPAMDModel(2, 400.0), r_paper=6e-7, dt=0.01)
    return {4: build_fmus(design(), tmp_path_factory.mktemp("a4"), platforms=["linux64"]),
            2: build_fmus(alpha2, tmp_path_factory.mktemp("a2"), platforms=["linux64"])}


class Folder:
    """An instance over an unzipped FMU folder, its log kept."""

    def __init__(self, fmu: Path, folder: Path | None = None):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[str] = []
        self._cb = make_callbacks(self.log)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(folder or extracted(fmu)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="x")
        self.fmu.instantiate(loggingOn=True, callbacks=self._cb)

    def start(self):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def serialized(self) -> bytes:
        state = self.fmu.getFMUstate()
        data = bytes(self.fmu.serializeFMUstate(state))
        self.fmu.freeFMUstate(state)
        return data


@pytest.mark.parametrize("model", ["controller", "structure"])
def test_a_state_of_another_build_is_refused_naming_both_guids(pairs, model):
    a4 = Folder(getattr(pairs[4], model)).start()
    a2 = Folder(getattr(pairs[2], model)).start()
    g4, g2 = a4.md.guid, a2.md.guid
    assert g4 != g2
    foreign = a2.serialized()
    with pytest.raises(FMICallException):
        a4.fmu.deSerializeFMUstate(foreign)
    # fmpy's logger proxy sends every instance's messages to the last callbacks made.
    log = a4.log + a2.log
    assert any(g2 in m and g4 in m and "another build" in m for m in log), log
    if model == "controller":  # the gain did not switch (the paper's α = 4 gain)
        assert a4.fmu.getReal([a4.vr["gain_roof_velocity"]])[0] == pytest.approx(-74660.94,
                                                                                  abs=0.01)
    own = a4.serialized()
    a4.fmu.deSerializeFMUstate(own)  # its own state is taken
    # In memory, too: a state object of the other build's library.
    state = a2.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        a4.fmu.setFMUstate(state)
    a2.fmu.freeFMUstate(state)
    for s in (a4, a2):
        s.fmu.terminate()
        s.fmu.freeInstance()


def test_a_state_is_as_large_as_its_model(tmp_path_factory, pairs):
    """The paper's frame: well under 2 kB per serialized state (it was 1.6 MB for the
    structure); a 10-storey building's is larger by its states, not by a fixed maximum."""
    sizes = {m: len(Folder(getattr(pairs[4], m)).start().serialized())
             for m in ("controller", "structure")}
    assert sizes["structure"] < 2048 and sizes["controller"] < 2048, sizes
    n = 10
    m = np.diag(np.full(n, 1e5))
    k = 2e8 * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    k[-1, -1] = 2e8
    big = cd.HPAMDModel(structure=(m, 0.002 * k, k))
    built = build_fmus(cd.design_controller(big, r_paper=6e-7, dt=0.01),
                       tmp_path_factory.mktemp("ten"), platforms=["linux64"])
    ten_size = len(Folder(built.structure).start().serialized())
    # 10 floors instead of 5: 10 more states and 5 more drifts, 8 bytes each.
    assert ten_size - sizes["structure"] == 8 * (10 + 5)


def _tampered(fmu: Path, tmp_path: Path, edit, recompute: bool = True) -> Path:
    folder = tmp_path / "fmu"
    shutil.copytree(extracted(fmu), folder)
    path = folder / "resources" / RESOURCE_FILE
    text = path.read_text(encoding="utf-8")
    body = text[:text.rindex("checksum ")]
    body = edit(body)
    path.write_text(body + (f"checksum {checksum(body.encode())}\n" if recompute
                            else text[text.rindex("checksum "):]), encoding="utf-8")
    return folder


def _refused(fmu: Path, folder: Path) -> list[str]:
    log: list[str] = []
    md = read_model_description(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    cb = make_callbacks(log)
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(loggingOn=True, callbacks=cb)
    slave.freeLibrary()
    return log


def _line(name, new):
    return lambda body: re.sub(rf"^{name} .*$", f"{name} {new}", body, count=1, flags=re.M)


@pytest.mark.parametrize("case,model,edit,recompute,message", [
    ("edited", "structure", _line("step", (0.002).hex()), False, "does not match its checksum"),
    ("step relabelled", "structure", _line("step", (0.002).hex()), True,
     "Ad, BEd are not the hold of the plant over its step"),
    ("huge entries", "structure",
     lambda b: re.sub(r"^(Ac \S+ \S+) \S+", lambda m: m.group(1) + " " + (2.0**1000).hex(), b,
                      count=1, flags=re.M), True, "Ac, Bc, Ec are not the plant"),
    ("format 99", "controller", _line("format", "99"), True, "has format 99"),
    ("decimal comma", "controller", _line("dt", "0,01"), True, "line"),
    ("negative dt", "controller", _line("dt", (-0.01).hex()), True, "dt must be positive"),
    ("sensors 0", "controller", _line("sensors", "0"), True, "'sensors' must be a whole number"),
    ("names", "controller", _line("variables", "a b"), True, "'variables' must name"),
    ("table", "controller", _line("stability_radius_jacobi", "inf"), True,
     "'stability_radius_jacobi'"),
    ("other model", "controller", _line("model", "HPAMDStructure"), True,
     "is the parameter file of HPAMDStructure"),
])
def test_a_resource_file_that_lies_is_refused_at_instantiation(pairs, tmp_path, case, model,
                                                               edit, recompute, message):
    fmu = getattr(pairs[4], model)
    log = _refused(fmu, _tampered(fmu, tmp_path, edit, recompute))
    assert any(message in m for m in log), (case, log)


def test_a_cut_resource_file_is_refused(pairs, tmp_path):
    fmu = pairs[4].structure
    folder = tmp_path / "cut"
    shutil.copytree(extracted(fmu), folder)
    path = folder / "resources" / RESOURCE_FILE
    path.write_bytes(path.read_bytes()[:4000])
    assert any("no checksum line" in m for m in _refused(fmu, folder))
