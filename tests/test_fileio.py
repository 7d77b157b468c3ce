"""Atomic file writing: a failure leaves the earlier file, or none, and no temporary file."""

import os
import stat

import pytest

from wmr_cosim.fileio import atomic_write, ensure_output_dir, write_json
from wmr_cosim.core.errors import UserError


def test_failed_write_keeps_the_earlier_file(tmp_path):
    target = tmp_path / "results.csv"
    target.write_text("earlier\n")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as f:
            f.write("half of the new")
            raise RuntimeError("interrupted")
    assert target.read_text() == "earlier\n"
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]


def test_failed_first_write_leaves_nothing(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(tmp_path / "summary.json") as f:
            f.write("{")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o644


def test_output_folder_that_is_a_file_is_a_user_error(tmp_path):
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(UserError, match="exists and is not a folder"):
        ensure_output_dir(f)
    assert ensure_output_dir(tmp_path / "a" / "b").is_dir()
