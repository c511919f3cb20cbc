"""Outputs written completely or not at all, by one writer at a time."""

from __future__ import annotations

import threading

import pytest
from helpers import killed_writer

from control_design.files import (
    MANIFEST_NAME,
    NotOwnedError,
    OutputBusyError,
    atomic_directory,
    atomic_files,
    listed_temporaries,
    output_lock,
    remove_stale_temporaries,
)


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir()
                  if p.name.startswith(".") and p.name != MANIFEST_NAME)


def test_concurrent_writers_of_one_folder_one_result_one_error(tmp_path):
    # Two writers overlap on purpose (the first waits inside its block until the
    # second has tried): the second is refused before its block runs, the first's
    # folder is complete, nothing temporary is left. Repeated to catch a race.
    out = tmp_path / "out"
    for trial in range(20):
        inside, tried = threading.Event(), threading.Event()
        errors, ran = [], []

        def first(trial=trial, inside=inside, tried=tried, ran=ran):
            with atomic_directory(out) as tmp:
                (tmp / "a.txt").write_text(f"first {trial}\n", encoding="utf-8")
                (tmp / "b.txt").write_text(f"first {trial}\n", encoding="utf-8")
                inside.set()
                tried.wait(10)
                ran.append("first")

        def second(inside=inside, tried=tried, errors=errors, ran=ran):
            inside.wait(10)
            try:
                with atomic_directory(out) as tmp:
                    ran.append("second")
                    (tmp / "a.txt").write_text("second\n", encoding="utf-8")
            except OutputBusyError as exc:
                errors.append(str(exc))
            finally:
                tried.set()

        threads = [threading.Thread(target=first), threading.Thread(target=second)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(20)
        assert ran == ["first"] and len(errors) == 1 and str(out) in errors[0]
        assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "a.txt", "b.txt"]
        assert {(out / n).read_text(encoding="utf-8") for n in ("a.txt", "b.txt")} == {
            f"first {trial}\n"}
        assert _leftovers(tmp_path) == []


def test_sequential_writers_replace_the_folder(tmp_path):
    out = tmp_path / "out"
    for text in ("one", "two"):
        with atomic_directory(out) as tmp:
            (tmp / "x.txt").write_text(text, encoding="utf-8")
    assert (out / "x.txt").read_text(encoding="utf-8") == "two"
    assert _leftovers(tmp_path) == []


def test_a_folder_that_is_a_user_file_is_not_replaced(tmp_path):
    user = tmp_path / "notes"
    user.write_text("mine", encoding="utf-8")
    with pytest.raises(NotOwnedError, match="notes: exists and is not a folder"), \
            atomic_directory(user):
        pass
    assert user.read_text(encoding="utf-8") == "mine"


def test_atomic_files_replace_all_or_none(tmp_path):
    a, b = tmp_path / "A.fmu", tmp_path / "B.fmu"
    for p in (a, b):
        p.write_text("old", encoding="utf-8")
    with pytest.raises(RuntimeError), atomic_files([a, b]) as (ta, tb):
        ta.write_text("new", encoding="utf-8")
        raise RuntimeError("the second one failed")
    assert [a.read_text(encoding="utf-8"), b.read_text(encoding="utf-8")] == ["old", "old"]
    assert _leftovers(tmp_path) == []
    with atomic_files([a, b]) as (ta, tb):
        ta.write_text("new a", encoding="utf-8")
        tb.write_text("new b", encoding="utf-8")
    assert [a.read_text(encoding="utf-8"), b.read_text(encoding="utf-8")] == ["new a", "new b"]
    assert _leftovers(tmp_path) == []


def test_the_lock_is_exclusive_and_released(tmp_path):
    out = tmp_path / "x"
    with output_lock(out) as lock:
        assert lock.exists()
        with pytest.raises(OutputBusyError), output_lock(out):
            pass
    assert not lock.exists()
    with output_lock(out):  # free again
        pass


def test_stale_temporaries_are_removed_and_nothing_else(tmp_path):
    stale = killed_writer(tmp_path, "results.csv", "chunk-1.parquet", "out.old")
    keep = [tmp_path / "results.csv", tmp_path / "notes.tmp", tmp_path / ".results.csv",
            tmp_path / ".other.abc.tmp",
            # A user's files of the temporaries' own pattern, not listed: never removed.
            tmp_path / ".results.csv.abc123.tmp", tmp_path / ".out.qq.old"]
    for p in keep:
        p.write_text("keep", encoding="utf-8")
    removed = remove_stale_temporaries(tmp_path, ["results.csv", "chunk-*.parquet", "out"])
    assert sorted(removed) == sorted(stale)
    assert all(p.read_text(encoding="utf-8") == "keep" for p in keep)
    assert not any(p.exists() for p in stale)
    assert listed_temporaries(tmp_path) == set()


def test_a_listed_temporary_replaced_by_a_link_is_not_followed(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "precious.txt").write_text("mine", encoding="utf-8")
    (tmp,) = killed_writer(tmp_path, "out.old")
    tmp.rmdir()
    tmp.symlink_to(target)
    assert remove_stale_temporaries(tmp_path, ["out"]) == []
    assert (target / "precious.txt").read_text(encoding="utf-8") == "mine"
    assert tmp.is_symlink()
