"""The launcher's supervisor starts a dead process again, after a backoff that doubles while
it keeps dying (real processes; the clock is passed in)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tools.launcher.platform import MAX_BACKOFF_S, Platform
from tools.launcher.processes import ManagedProcess


def _sleeper(tmp_path: Path) -> ManagedProcess:
    return ManagedProcess(
        name="sleeper",
        command=[sys.executable, "-c", "import time; time.sleep(120)"],
        log_path=tmp_path / "sleeper.log",
    )


def _killed(process: ManagedProcess) -> None:
    assert process.popen is not None
    process.popen.kill()
    process.popen.wait(10)


def test_a_dead_process_is_restarted_after_a_doubling_backoff(tmp_path: Path) -> None:
    platform = Platform(tmp_path)
    process = _sleeper(tmp_path)
    process.start()
    platform.processes.append(process)
    try:
        now = time.monotonic()
        assert platform.supervise(now) == []
        first_pid = process.pid
        _killed(process)
        assert platform.supervise(now) == []  # scheduled in 1 s
        assert platform.supervise(now + 0.5) == []
        assert platform.supervise(now + 1.1) == ["sleeper"]
        assert process.alive() and process.pid != first_pid
        _killed(process)
        assert platform.supervise(now + 2.0) == []  # scheduled in 2 s this time
        assert platform.supervise(now + 3.5) == []
        assert platform.supervise(now + 4.1) == ["sleeper"]
        assert platform.restarts["sleeper"].count == 2
        assert platform.restarts["sleeper"].backoff_s <= MAX_BACKOFF_S
        described = platform.describe()["processes"]
        assert described == [
            {"name": "sleeper", "pid": process.pid, "log": str(process.log_path), "restarts": 2}
        ]
    finally:
        platform.stop()
