"""Atomic writing of result files (twmr_drake/files.py): a file appears whole or not at all, a
failed write leaves neither the file nor a temporary, and stale temporaries are removed."""

import os
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure  # no pyplot: no backend is selected

from twmr_drake import files
from twmr_drake.errors import OutputError


def dead_pid() -> int:
    """The PID of a process that has exited (reaped, so it no longer exists)."""
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True,
                          capture_output=True, text=True)  # fmt: skip
    return int(proc.stdout)


def stale_temporary(directory, name="run.npz", pid=None):
    path = directory / f".{name}.{pid or dead_pid()}.0123abcd{files.TEMP_SUFFIX}"
    path.write_bytes(b"half a file")
    return path


class Boom(RuntimeError):
    pass


def test_writers_write_what_they_are_given(tmp_path):
    assert files.write_text(tmp_path / "a.md", "θ = 0.1\n").read_bytes() == "θ = 0.1\n".encode()
    assert files.write_bytes(tmp_path / "b.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
    arrays = {"t": np.arange(3) * 0.1, "state": np.eye(4)}
    with np.load(files.save_npz(tmp_path / "c.npz", **arrays)) as npz:
        assert set(npz.files) == set(arrays)
        np.testing.assert_array_equal(npz["state"], arrays["state"])
    fig = Figure()
    png = files.save_figure(fig, tmp_path / "d.png", dpi=20).read_bytes()
    svg = files.save_figure(fig, tmp_path / "e.svg").read_text()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and "<svg" in svg
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "a.md",
        "b.bin",
        "c.npz",
        "d.png",
        "e.svg",
    ]


def test_replacing_keeps_the_umask_permissions(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("old")
    files.write_text(path, "new")
    umask = os.umask(0)
    os.umask(umask)
    assert path.read_text() == "new" and (path.stat().st_mode & 0o777) == (0o666 & ~umask)


@pytest.mark.parametrize("existing", [None, b"previous result"])
def test_a_write_that_raises_midway_leaves_no_file_and_no_temporary(tmp_path, existing):
    path = tmp_path / "result.npz"
    if existing is not None:
        path.write_bytes(existing)
    seen = []
    with pytest.raises(Boom):
        with files.atomic_output(path) as stream:
            stream.write(b"the first half")
            stream.flush()
            seen = [p.name for p in tmp_path.iterdir()]
            raise Boom("disk on fire")
    assert any(files.is_temporary(n) for n in seen)  # the data went to a temporary meanwhile
    assert [p.name for p in tmp_path.iterdir()] == ([] if existing is None else ["result.npz"])
    if existing is not None:
        assert path.read_bytes() == existing  # untouched


def test_a_figure_that_fails_to_render_leaves_nothing(tmp_path):
    fig = Figure()
    fig.text(0.5, 0.5, "$\\notacommand$")  # mathtext fails while the figure is being written
    with pytest.raises(ValueError):
        files.save_figure(fig, tmp_path / "f.png")
    assert list(tmp_path.iterdir()) == []


def test_a_missing_directory_is_one_output_error(tmp_path):
    with pytest.raises(OutputError, match=r"cannot write .*nowhere/x\.json: No such file"):
        files.write_text(tmp_path / "nowhere" / "x.json", "{}")


def test_a_killed_writer_leaves_only_a_temporary_which_the_next_write_removes(tmp_path):
    code = (
        "import os, sys\n"
        "from twmr_drake import files\n"
        "with files.atomic_output(sys.argv[1]) as s:\n"
        "    s.write(b'half'); s.flush(); os._exit(9)  # no cleanup at all: as if killed\n"
    )
    target = tmp_path / "summary.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-c", code, str(target)], env=env, timeout=60)
    assert proc.returncode == 9
    (leftover,) = tmp_path.iterdir()
    assert files.is_temporary(leftover) and leftover.name.startswith(".summary.json.")
    files.write_text(tmp_path / "report.md", "# report\n")  # the first write of this process here
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


def test_stale_temporaries_are_removed_and_live_ones_kept(tmp_path):
    stale = stale_temporary(tmp_path)
    live = stale_temporary(tmp_path, "fig.png", pid=os.getpid())  # a writer still running
    parent = stale_temporary(tmp_path, "other.md", pid=os.getppid())
    unrelated = tmp_path / ".run.npz.1.0123abcd.tmp"  # not our suffix: never touched
    unrelated.write_text("x")
    assert files.remove_stale_temporaries(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [live.name, parent.name, unrelated.name]
    )
    assert files.remove_stale_temporaries(tmp_path / "missing") == []


def test_writing_into_a_directory_cleans_it_once(tmp_path):
    first = stale_temporary(tmp_path, "a.npz")
    files.write_text(tmp_path / "b.md", "b")
    assert not first.exists()
    second = stale_temporary(tmp_path, "c.npz")  # appears after this process's first write
    files.write_text(tmp_path / "d.md", "d")
    assert second.exists()  # one scan per directory and process
    assert files.remove_stale_temporaries(tmp_path) == [second]


@pytest.mark.parametrize(
    "name, expected",
    [
        (".run.npz.123.0123abcd.twmr-tmp", True),
        (".a.b.c.7.ffffffff.twmr-tmp", True),
        ("run.npz", False),
        (".run.npz.123.0123abcd.tmp", False),
        (".run.npz.x.0123abcd.twmr-tmp", False),
    ],
)
def test_temporary_names_are_recognised(name, expected):
    assert files.is_temporary(name) is expected
    assert files.is_temporary(files.temporary_path(f"/d/{name.strip('.')}"))
