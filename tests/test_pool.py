"""Worker processes (analysis/pool.py): a worker ends itself when the process that started it is
killed, instead of running its queued tasks for nobody."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from twmr_drake.analysis import pool

PARENT = textwrap.dedent(
    """
    import time
    from twmr_drake.analysis.pool import spawn_pool

    def main():
        with spawn_pool(1) as p:
            pid = p.submit(__import__("os").getpid).result()
            print(pid, flush=True)
            p.submit(time.sleep, 600)  # a long task the parent will never collect
            time.sleep(600)

    if __name__ == "__main__":
        main()
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by its new parent) counts as gone
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_worker_exits_when_its_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        worker = int(parent.stdout.readline())
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10 * pool.PARENT_POLL + 5.0
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _alive(worker)
    finally:
        if parent.poll() is None:
            parent.kill()
        try:
            if _alive(worker):
                os.kill(worker, signal.SIGKILL)
        except (NameError, ProcessLookupError):
            pass


def test_spawn_pool_checks_its_size():
    with pytest.raises(ValueError, match=r"workers must be an integer in \[1, 32\]"):
        pool.spawn_pool(0)
