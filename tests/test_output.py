"""Writing output files all or none (flatnr.output): every file or none of them, no
temporary file left, the mode of a new file; path checks that name the parameter."""

import errno
import os
from pathlib import Path

import pytest

from flatnr import output
from flatnr.errors import ParameterError


def entries(directory):
    return sorted(path.name for path in Path(directory).iterdir())


def test_every_file_is_written_with_the_mode_of_a_new_file(tmp_path):
    """Two files appear, an existing one is replaced, the modes are those open() gives
    (0666 less the umask), and the paths come back in order."""
    (tmp_path / "b.txt").write_text("old")
    reference = tmp_path / "reference"
    reference.write_text("")
    paths = output.write_files({tmp_path / "a.bin": lambda stream: stream.write(b"\x00a"),
                                tmp_path / "b.txt": lambda stream: stream.write(b"new")})
    assert paths == [tmp_path / "a.bin", tmp_path / "b.txt"]
    assert (tmp_path / "a.bin").read_bytes() == b"\x00a"
    assert (tmp_path / "b.txt").read_text() == "new"
    assert entries(tmp_path) == ["a.bin", "b.txt", "reference"]
    for path in paths:
        assert path.stat().st_mode == reference.stat().st_mode


def test_a_failed_writer_leaves_nothing(tmp_path):
    """The second writer fails (disk full): no file, no temporary file, the old content
    kept; the error is an OSError naming that file, with the system's errno."""
    (tmp_path / "b").write_text("old")

    def full(stream):
        stream.write(b"partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(output.OutputError) as caught:
        output.write_files({tmp_path / "a": lambda stream: stream.write(b"a"),
                            tmp_path / "b": full})
    assert isinstance(caught.value, OSError) and caught.value.errno == errno.ENOSPC
    assert caught.value.path == tmp_path / "b"
    assert str(tmp_path / "b") in str(caught.value) and "No space left" in str(caught.value)
    assert entries(tmp_path) == ["b"] and (tmp_path / "b").read_text() == "old"


def test_a_writer_that_raises_anything_else_is_an_output_error(tmp_path):
    def broken(stream):
        raise ValueError("cannot draw this")

    with pytest.raises(output.OutputError, match="ValueError: cannot draw this"):
        output.write_files([(tmp_path / "a", broken)])
    assert entries(tmp_path) == []


def test_an_interrupt_is_not_wrapped_and_leaves_nothing(tmp_path):
    def interrupted(stream):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        output.write_files({tmp_path / "a": interrupted})
    assert entries(tmp_path) == []


def test_a_failed_rename_removes_the_files_already_renamed(tmp_path, monkeypatch):
    renames = iter([os.replace, OSError(errno.EIO, os.strerror(errno.EIO))])

    def replace(*paths):
        rename = next(renames)
        if isinstance(rename, OSError):
            raise rename
        rename(*paths)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(output.OutputError) as caught:
        output.write_files({tmp_path / "a": lambda s: s.write(b"a"),
                            tmp_path / "b": lambda s: s.write(b"b")})
    assert caught.value.path == tmp_path / "b" and caught.value.errno == errno.EIO
    assert entries(tmp_path) == []


def test_files_are_read_lazily(tmp_path):
    """An iterable of pairs is consumed one pair at a time: each file is written to its
    temporary file before the next pair is asked for, and renamed only at the end."""
    seen = []

    def pairs():
        for name in ("a", "b"):
            seen.append(entries(tmp_path))
            yield tmp_path / name, lambda stream, name=name: stream.write(name.encode())

    output.write_files(pairs())
    assert seen[0] == [] and len(seen[1]) == 1 and seen[1][0].startswith(output.PREFIX)
    assert entries(tmp_path) == ["a", "b"]


@pytest.mark.parametrize("name, text", [
    ("", "empty"), (".", "is a directory"), ("missing/x", "does not exist"),
    ("fifo", "not a regular file"), ("x" * 300, "File name too long"),
])
def test_check_file_names_the_parameter(tmp_path, name, text):
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(ParameterError, match=text) as caught:
        output.check_file("csv", name if name in ("", ".") else str(tmp_path / name))
    assert caught.value.parameter == "csv"


def test_check_directory(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    assert output.check_directory("outdir", tmp_path / "new" / "deeper") == \
        tmp_path / "new" / "deeper"
    for name, text in (("file", "not a directory"), ("file/sub", "not a directory")):
        with pytest.raises(ParameterError, match=text):
            output.check_directory("outdir", tmp_path / name)
    with pytest.raises(ParameterError, match="empty"):
        output.check_directory("outdir", "")
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(ParameterError, match="not writable") as caught:
        output.check_directory("outdir", tmp_path)
    assert caught.value.parameter == "outdir"
    assert list(tmp_path.iterdir()) == [tmp_path / "file"]


def test_the_benchmark_table_is_written_all_or_none(tmp_path, monkeypatch):
    """flatnr.bench.write goes through write_files: a failing rename leaves nothing."""
    from flatnr.paper import benchmark

    assert benchmark.write({"a": 1}, tmp_path / "b.json").read_text() == '{\n  "a": 1\n}\n'
    monkeypatch.setattr(os, "replace", lambda *args: (_ for _ in ()).throw(OSError(5, "EIO")))
    with pytest.raises(OSError):
        benchmark.write({"a": 2}, tmp_path / "c.json")
    assert entries(tmp_path) == ["b.json"]
