"""The package's one atomic writer (contour_env.learn.atomic) and the files written through it."""

from __future__ import annotations

import os
import stat

import pytest

from contour_env.learn.atomic import atomic_folder, write_atomic


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("data", ["text ⚠\r\n", b"\x00\x01bytes", "callable"])
def test_written_file_has_the_permissions_of_a_plain_open(tmp_path, data):
    plain = tmp_path / "plain"
    plain.write_text("x")
    target = tmp_path / "target"
    if data == "callable":
        write_atomic(target, lambda p: open(p, "w").write("from a writer"))
        assert target.read_text() == "from a writer"
    else:
        write_atomic(target, data)
        got = target.read_bytes()
        assert got == (data if isinstance(data, bytes) else data.encode("utf-8"))  # no newline
    assert _mode(target) == _mode(plain)  # 0o644 under the usual umask, not mkstemp's 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain", "target"]


def test_the_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        write_atomic(tmp_path / "private", "x")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "private") == 0o600


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "config.yaml"
    target.write_text("old")

    def broken(path):
        open(path, "w").write("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_atomic(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["config.yaml"]


def test_run_files_are_readable_like_any_other_file(tmp_path):
    """Run folders' config.yaml used to be written 0o600 (mkstemp's mode)."""
    from contour_env.learn.runs import write_config

    write_config(tmp_path, {"a": 1})
    plain = tmp_path / "plain"
    plain.write_text("x")
    assert _mode(tmp_path / "config.yaml") == _mode(plain)


# ---------------------------------------------------------------- whole folders
def test_a_folder_appears_whole_with_the_mode_of_a_plain_mkdir(tmp_path):
    (tmp_path / "plain").mkdir()
    dest = tmp_path / "agents" / "a"  # its parent made too
    with atomic_folder(dest) as work:
        (work / "f").write_text("x")
        assert not dest.exists()  # nothing at the target while the folder is filled
    assert (dest / "f").read_text() == "x"
    assert _mode(dest) == _mode(tmp_path / "plain")  # not mkdtemp's 0o700
    assert [p.name for p in dest.parent.iterdir()] == ["a"]


def test_a_failed_folder_leaves_nothing_and_an_existing_one_is_kept(tmp_path):
    dest = tmp_path / "a"
    with pytest.raises(RuntimeError, match="conversion failed"):
        with atomic_folder(dest) as work:
            (work / "half").write_text("x")
            raise RuntimeError("conversion failed")
    assert list(tmp_path.iterdir()) == []
    dest.mkdir()
    (dest / "old").write_text("kept")
    with pytest.raises(FileExistsError, match="exists"):
        with atomic_folder(dest) as work:
            (work / "new").write_text("x")
    assert [p.name for p in dest.iterdir()] == ["old"] and len(list(tmp_path.iterdir())) == 1
    with atomic_folder(dest, replace=True) as work:
        (work / "new").write_text("x")
    assert [p.name for p in dest.iterdir()] == ["new"] and len(list(tmp_path.iterdir())) == 1


def test_a_failed_folder_removes_the_folders_above_it_that_it_made(tmp_path):
    """``train.py --export RUN agents/new/x`` that failed left an empty ``agents/new/``."""
    (tmp_path / "kept").mkdir()
    dest = tmp_path / "kept" / "new" / "deeper" / "a"
    with pytest.raises(RuntimeError, match="export failed"):
        with atomic_folder(dest) as work:
            (work / "half").write_text("x")
            raise RuntimeError("export failed")
    assert [p.name for p in tmp_path.iterdir()] == ["kept"]
    assert list((tmp_path / "kept").iterdir()) == []  # it existed before: kept


def test_file_in_the_way_is_the_nearest_existing_part_that_is_not_a_folder(tmp_path):
    from contour_env.learn.atomic import file_in_the_way

    (tmp_path / "f").write_text("x")
    (tmp_path / "d").mkdir()
    assert file_in_the_way(tmp_path / "f") == tmp_path / "f"
    assert file_in_the_way(tmp_path / "f" / "a" / "b") == tmp_path / "f"
    assert file_in_the_way(tmp_path / "d") is None
    assert file_in_the_way(tmp_path / "d" / "new" / "deeper") is None
    assert file_in_the_way(str(tmp_path / "f" / "a")) == tmp_path / "f"  # a str is taken too


def test_unwritable_names_the_nearest_existing_folder_and_the_systems_reason(read_only, tmp_path):
    from contour_env.learn.atomic import file_problem, unwritable

    assert unwritable(tmp_path) is None and unwritable(tmp_path / "new" / "deeper") is None
    assert not (tmp_path / "new").exists()  # the probe makes nothing that stays
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro"]
    where, why = unwritable(read_only)
    assert where == read_only and why
    with pytest.raises(OSError):
        (read_only / "f").write_text("x")
    with pytest.raises(OSError) as exc:  # the reason is the one making a folder gets
        (read_only / "d").mkdir()
    assert why == exc.value.strerror
    assert unwritable(read_only / "a" / "b") == (read_only, why)
    assert file_problem(read_only / "a.json") == f"{read_only} cannot be written ({why})"
    (tmp_path / "f").write_text("x")
    assert file_problem(tmp_path / "f" / "a.json") == f"{tmp_path / 'f'} is a file, not a folder"
    assert file_problem(tmp_path) == f"{tmp_path} is a folder; expected a file"
    assert file_problem(tmp_path / "new" / "a.json") is None


def test_replace_problem_guards_what_force_would_delete(tmp_path, monkeypatch):
    """``--force`` deletes a folder to write it anew: never the working folder or one above it
    (``--out .`` once emptied the working folder, then crashed), and only a folder that holds
    an earlier output's marker file; an empty or missing folder may always be replaced."""
    from contour_env.learn.atomic import replace_problem

    work = tmp_path / "work"
    (work / "sub").mkdir(parents=True)
    monkeypatch.chdir(work / "sub")
    assert "the working folder" in replace_problem(".", ("m.json",), "a board")
    assert "holds the working folder" in replace_problem("..", ("m.json",), "a board")
    assert "holds the working folder" in replace_problem(tmp_path, ("m.json",), "a board")
    (work / "sub" / "m.json").write_text("{}")  # the marker does not make the cwd replaceable
    assert "the working folder" in replace_problem(work / "sub", ("m.json",), "a board")
    other = tmp_path / "other"
    assert replace_problem(other, ("m.json",), "a board") is None  # missing
    other.mkdir()
    assert replace_problem(other, ("m.json",), "a board") is None  # empty
    (other / "notes.txt").write_text("keep")
    line = replace_problem(other, ("m.json", "n.csv"), "a board")
    assert line.startswith("it is not empty and holds no m.json or n.csv, so it is not a board")
    (other / "n.csv").write_text("")
    assert replace_problem(other, ("m.json", "n.csv"), "a board") is None
    assert "home folder" in replace_problem(os.path.expanduser("~"), ("m.json",), "a board")
    assert (other / "notes.txt").read_text() == "keep"  # it only looks


def test_out_file_check_names_a_folder_before_offering_force(tmp_path):
    """An --out that is a folder was told "exists; give --force", and then with --force "is a
    folder" (the transfer probe, contour_estimate): the folder is named first now."""
    from contour_env.learn.atomic import out_file_check

    with pytest.raises(
        ValueError, match=rf"^--out {tmp_path}: {tmp_path} is a folder; expected a file$"
    ):
        out_file_check(tmp_path, force=False)
    f = tmp_path / "x.json"
    out_file_check(f, force=False)  # a new file: fine
    f.write_text("{}")
    with pytest.raises(ValueError, match="exists; give --force to replace it$"):
        out_file_check(f, force=False)
    out_file_check(f, force=True)
    assert f.read_text() == "{}"  # checked, never touched
