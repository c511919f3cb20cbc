"""``build_fmus`` writes the controller and structure FMUs as one unit.

The two builders are replaced by fakes that write which build they belong
to (and can wait or fail), so that the pair logic is tested without
pythonfmu: a failed build leaves the old pair, a concurrent build into the
same folder is refused before it starts, and a killed build's temporaries
are removed by the next.
"""

from __future__ import annotations

import threading

import pytest
from helpers import killed_writer

import control_design as cd
from control_design.files import MANIFEST_NAME, NotOwnedError, OutputBusyError
from hpamd_fmu import build

DESIGN = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)


@pytest.fixture
def fake_builders(monkeypatch):
    """Builders that write "<tag>" (the build's delay) into the FMU path."""
    hooks = {"before_structure": None, "fail_structure": False}

    def controller(out, gain, *, delay, **kwargs):
        out.write_text(f"{delay}", encoding="utf-8")
        return out, ()

    def structure(out, plant, **kwargs):
        if hooks["before_structure"] is not None:
            hooks["before_structure"]()
        if hooks["fail_structure"]:
            raise build.BuildError("structure failed")
        # The structure records the controller it is paired with: the file beside it.
        # The newest: a user's file of the same pattern may lie beside it.
        ctrl = sorted(out.parent.glob(".HPAMDController.fmu.*.tmp"),
                      key=lambda p: p.stat().st_mtime_ns)
        out.write_text(ctrl[-1].read_text(encoding="utf-8") if ctrl else "?", encoding="utf-8")
        return out, ()

    # The one-FMU builders that build_fmus calls, each returning (path, build notes).
    monkeypatch.setattr(build, "_controller", controller)
    monkeypatch.setattr(build, "_structure", structure)
    return hooks


def _pair(folder):
    return [(folder / f"{m}.fmu").read_text(encoding="utf-8")
            for m in (build.CONTROLLER_MODEL, build.STRUCTURE_MODEL)]


def _hidden(folder):
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith(".")) + \
        sorted(p.name for p in folder.iterdir()
               if p.name.startswith(".") and p.name != MANIFEST_NAME)


def test_a_failed_structure_build_keeps_the_old_pair(tmp_path, fake_builders):
    out = tmp_path / "fmus"
    build.build_fmus(DESIGN, out, delay=0.001)
    assert _pair(out) == ["0.001", "0.001"]
    fake_builders["fail_structure"] = True
    with pytest.raises(build.BuildError):
        build.build_fmus(DESIGN, out, delay=0.002)
    assert _pair(out) == ["0.001", "0.001"]  # neither FMU of the failed build
    assert _hidden(out) == []


def test_concurrent_builds_into_one_folder_one_pair_one_error(tmp_path, fake_builders):
    out = tmp_path / "fmus"
    inside, tried = threading.Event(), threading.Event()
    errors = []

    def wait_for_the_other():
        inside.set()
        tried.wait(10)

    fake_builders["before_structure"] = wait_for_the_other

    def first():
        build.build_fmus(DESIGN, out, delay=0.001)

    def second():
        inside.wait(10)
        try:
            build.build_fmus(DESIGN, out, delay=0.002)
        except OutputBusyError as exc:
            errors.append(str(exc))
        finally:
            tried.set()

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(20)
    assert len(errors) == 1 and str(out) in errors[0]
    assert _pair(out) == ["0.001", "0.001"]  # the first build's pair, matched
    assert _hidden(out) == []


def test_a_killed_build_leaves_nothing_the_next_build_keeps(tmp_path, fake_builders):
    out = tmp_path / "fmus"
    out.mkdir()
    # What kill -9 during a build leaves: listed temporaries of both FMUs (and of
    # the controller's archive inside its temporary).
    (ctrl_tmp, _) = killed_writer(out, "HPAMDController.fmu", "HPAMDStructure.fmu")
    killed_writer(out, ctrl_tmp.name)
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    # A user's file of a temporary's pattern is not the toolbox's: kept.
    (out / ".HPAMDController.fmu.mine.tmp").write_text("mine", encoding="utf-8")
    build.build_fmus(DESIGN, out, delay=0.003)
    assert _pair(out) == ["0.003", "0.003"]
    assert _hidden(out) == [".HPAMDController.fmu.mine.tmp"]
    assert (out / "notes.txt").read_text(encoding="utf-8") == "mine"


def test_a_users_files_in_the_fmu_folder_are_kept_and_never_replaced(tmp_path, fake_builders):
    # A user's README beside the FMUs is left alone; a user's FMU of the name the
    # build writes is refused (not replaced); a pair the toolbox built is replaced.
    out = tmp_path / "fmus"
    out.mkdir()
    (out / "README.md").write_text("mine", encoding="utf-8")
    build.build_fmus(DESIGN, out, delay=0.001)
    build.build_fmus(DESIGN, out, delay=0.002)
    assert _pair(out) == ["0.002", "0.002"]
    assert (out / "README.md").read_text(encoding="utf-8") == "mine"
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / f"{build.CONTROLLER_MODEL}.fmu").write_text("their own", encoding="utf-8")
    with pytest.raises(NotOwnedError, match="not written by hpamd"):
        build.build_fmus(DESIGN, theirs, delay=0.001)
    assert (theirs / f"{build.CONTROLLER_MODEL}.fmu").read_text(encoding="utf-8") == "their own"
    assert not (theirs / f"{build.STRUCTURE_MODEL}.fmu").exists()
