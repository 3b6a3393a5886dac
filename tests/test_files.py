"""Atomic writes (`jaxplan._files`): a finished block replaces the file, a failed one leaves the old file and no
temporary file behind."""

from __future__ import annotations

import pytest

from jaxplan._files import atomic_path, atomic_write


def test_atomic_write_replaces_the_file_when_the_block_ends(tmp_path):
    f = tmp_path / "sub" / "out.json"  # the directory is made
    with atomic_write(f) as fh:
        fh.write("new")
        assert not f.exists()  # nothing at the destination while the block writes
    assert f.read_text() == "new" and [p.name for p in f.parent.iterdir()] == ["out.json"]
    with atomic_write(f, "wb") as fh:
        fh.write(b"\x00bytes")
    assert f.read_bytes() == b"\x00bytes"


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    f = tmp_path / "out.json"
    f.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(f) as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert f.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_atomic_path_for_writers_that_take_a_path(tmp_path):
    f = tmp_path / "rec.rrd"
    with atomic_path(f, suffix=".rrd.tmp") as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".rrd.tmp")
        tmp.write_bytes(b"data")
    assert f.read_bytes() == b"data" and not tmp.exists()
    with pytest.raises(RuntimeError):
        with atomic_path(f) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("writer failed")
    assert f.read_bytes() == b"data" and [p.name for p in tmp_path.iterdir()] == ["rec.rrd"]


def test_atomic_write_rejects_modes_that_are_not_a_plain_write(tmp_path):
    with pytest.raises(ValueError, match="mode must be 'w' or 'wb', got 'a'"):
        with atomic_write(tmp_path / "x", "a"):
            pass


def test_written_files_get_the_mode_of_a_plain_open(tmp_path):
    """A new file gets 0o666 less the umask (not `tempfile`'s owner-only 0o600); a replaced file keeps its mode."""
    import os
    import stat

    old = os.umask(0o022)
    try:
        f = tmp_path / "new.json"
        with atomic_write(f) as fh:
            fh.write("{}")
        assert stat.S_IMODE(f.stat().st_mode) == 0o644
        os.chmod(f, 0o640)
        with atomic_write(f) as fh:
            fh.write("[]")
        assert stat.S_IMODE(f.stat().st_mode) == 0o640
        with atomic_path(tmp_path / "rec.rrd") as p:
            p.write_bytes(b"x")
        assert stat.S_IMODE((tmp_path / "rec.rrd").stat().st_mode) == 0o644
        os.umask(0o077)
        with atomic_write(tmp_path / "private.json") as fh:
            fh.write("{}")
        assert stat.S_IMODE((tmp_path / "private.json").stat().st_mode) == 0o600
    finally:
        os.umask(old)
