"""Atomic writes: complete replacement or nothing."""

import os

import pytest

from tidem.io.atomic import atomic_open, atomic_write_bytes, atomic_write_text


def test_write_replaces_content_and_leaves_no_temp_file(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    atomic_write_text(target, "first\n")
    atomic_write_text(target, "second\n")
    assert target.read_text() == "second\n"
    assert os.listdir(target.parent) == ["out.txt"]


def test_bytes_and_permissions_like_a_normal_file(tmp_path):
    target = tmp_path / "data.bin"
    atomic_write_bytes(target, b"\x00\x01")
    reference = tmp_path / "ref.bin"
    reference.write_bytes(b"")
    assert target.read_bytes() == b"\x00\x01"
    assert (target.stat().st_mode & 0o777) == (reference.stat().st_mode & 0o777)


def test_failure_keeps_old_file_and_removes_temp(tmp_path):
    target = tmp_path / "state.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(target, "w") as handle:
            handle.write("partial new content")
            raise RuntimeError("simulated crash while writing")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["state.txt"]


def test_read_modes_are_refused(tmp_path):
    with pytest.raises(ValueError):
        with atomic_open(tmp_path / "x", "r+"):
            pass
