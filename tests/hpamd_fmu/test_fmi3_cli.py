"""``hpamd fmu build --fmi-version`` and ``hpamd cosim --fmus``: the version read from the files."""

from __future__ import annotations

import json
import shutil

import pytest
from fmpy import read_model_description
from fmu_support import built_fmus, built_fmus3

from control_design.cli import main

#: The CLI's peaks against the sampled-data model (as for FMI 2.0).
PEAK_RTOL = 1e-12


def test_build_writes_fmi3_fmus(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path), "--fmi-version", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fmi_version"] == 3 and doc["kind"] == "native"
    for name in ("HPAMDController", "HPAMDStructure"):
        assert read_model_description(str(tmp_path / f"{name}.fmu")).fmiVersion == "3.0"


@pytest.mark.parametrize("kind", ["native", "python"])
def test_cosim_reads_the_version_and_kind_from_prebuilt_fmus(tmp_path_factory, capsys, kind):
    if kind == "python":
        pytest.importorskip("pythonfmu3", reason="pythonfmu3: pip install '.[fmi3]'")
    fmus = built_fmus3(tmp_path_factory, kind)
    assert main(["cosim", "--fmus", str(fmus.controller.parent), "--duration", "2",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fmi_version"] == 3 and doc["kind"] == kind
    assert max(doc["relative_difference"].values()) <= PEAK_RTOL


def test_mixed_or_mismatched_versions_are_one_line_errors(tmp_path_factory, tmp_path, capsys):
    fmi3 = built_fmus3(tmp_path_factory, "native")
    fmi2 = built_fmus(tmp_path_factory, "native")
    assert main(["cosim", "--fmus", str(fmi3.controller.parent), "--fmi-version", "2",
                 "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hpamd: error: ") and err.count("\n") == 1
    assert "is an FMI 3.0 FMU; give --fmi-version 3" in err
    shutil.copy(fmi3.controller, tmp_path / "HPAMDController.fmu")
    shutil.copy(fmi2.structure, tmp_path / "HPAMDStructure.fmu")
    assert main(["cosim", "--fmus", str(tmp_path), "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "build both with the same --fmi-version" in err
