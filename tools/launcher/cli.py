"""`python -m tools.launcher {run,up,down,status,demo}`.

`run` supervises the platform in the foreground (Ctrl-C stops everything). `up` starts a
detached `run` and returns once it reports ready, or prints why it failed. `down` stops it,
`status` reports each process and its health, `demo` starts the platform, runs the short
scenario through the gateway and shuts down.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import httpx

from shared.structured_logging import configure_logging
from tools.launcher.platform import Platform, default_run_dir
from tools.launcher.processes import StartFailed


def _state_path(run_dir: Path) -> Path:
    return run_dir / "platform.json"


def _write_state(run_dir: Path, state: dict[str, Any]) -> None:
    path = _state_path(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=2))
    tmp.replace(path)


def _read_state(run_dir: Path) -> dict[str, Any] | None:
    try:
        state: dict[str, Any] = json.loads(_state_path(run_dir).read_text())
        return state
    except (OSError, ValueError):
        return None


def _pid_alive(pid: int | None) -> bool:
    if not pid:
        return False
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def cmd_run(run_dir: Path) -> int:
    platform = Platform(run_dir)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    _write_state(run_dir, {"status": "starting", "supervisor_pid": os.getpid()})
    try:
        platform.start()
    except StartFailed as exc:
        _write_state(run_dir, {"status": "failed", "error": str(exc)})
        print(exc, file=sys.stderr)
        return 1
    _write_state(run_dir, {"status": "ready", **platform.describe()})
    print(
        f"platform ready: gateway at {platform.describe()['gateway_url']} "
        f"(logs in {platform.logs}); Ctrl-C stops it",
        flush=True,
    )
    while not stop.wait(1.0):
        # A dead service is started again after a backoff; meanwhile the platform is degraded.
        restarted = platform.supervise()
        if failed := platform.failed():
            _write_state(run_dir, {"status": "degraded", "exited": failed, **platform.describe()})
        elif restarted:
            _write_state(run_dir, {"status": "ready", **platform.describe()})
    platform.stop()
    _write_state(run_dir, {"status": "stopped"})
    return 0


def cmd_up(run_dir: Path) -> int:
    state = _read_state(run_dir)
    if state and _pid_alive(state.get("supervisor_pid")) and state.get("status") != "stopped":
        print(f"already running (supervisor pid {state['supervisor_pid']}); `make status`")
        return 0
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    _write_state(run_dir, {"status": "starting"})
    with (run_dir / "logs" / "launcher.log").open("ab") as log:
        child = subprocess.Popen(
            [sys.executable, "-m", "tools.launcher", "run"],
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, "HRI_RUN_DIR": str(run_dir)},
        )
    print("starting the platform (the first start converts the LLM weights) ...", flush=True)
    try:
        while True:
            state = _read_state(run_dir) or {}
            if state.get("status") == "ready":
                print(f"platform up: gateway at {state['gateway_url']}, logs in {state['logs']}")
                return 0
            if state.get("status") == "failed" or child.poll() is not None:
                print(
                    state.get("error", "launcher exited; see .run/logs/launcher.log"),
                    file=sys.stderr,
                )
                return 1
            time.sleep(0.3)
    except KeyboardInterrupt:
        child.send_signal(signal.SIGTERM)
        child.wait(30)
        print("interrupted: platform stopped", file=sys.stderr)
        return 130


def cmd_down(run_dir: Path) -> int:
    state = _read_state(run_dir)
    pid = state.get("supervisor_pid") if state else None
    if not _pid_alive(pid):
        print("platform is not running")
        return 0
    assert pid is not None
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + 30
    while _pid_alive(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    for process in (state or {}).get("processes", []):
        if _pid_alive(process.get("pid")):
            os.kill(process["pid"], signal.SIGKILL)
    print("platform stopped")
    return 0


def cmd_status(run_dir: Path) -> int:
    state = _read_state(run_dir)
    if not state or not _pid_alive(state.get("supervisor_pid")):
        print("platform is not running")
        return 3
    print(f"status: {state.get('status')}  (supervisor pid {state.get('supervisor_pid')})")
    healthy = state.get("status") == "ready"
    env = state.get("env", {})
    urls = {
        name.removeprefix("HRI_").removesuffix("_URL").lower(): url
        for name, url in env.items()
        if name.startswith("HRI_") and name.endswith("_URL")
    }
    urls["gateway"] = state.get("gateway_url", "")
    for process in state.get("processes", []):
        alive = _pid_alive(process.get("pid"))
        health = "-"
        if process["name"] in urls:
            try:
                code = httpx.get(
                    f"{urls[process['name']]}/healthz", timeout=2, trust_env=False
                ).status_code
                health = "healthy" if code == 200 else f"http {code}"
            except httpx.HTTPError as exc:
                health = type(exc).__name__
        healthy &= alive and health in ("healthy", "-")
        restarts = process.get("restarts", 0)
        print(
            f"  {process['name']:<10} pid {process['pid']:<8} "
            f"{'running' if alive else 'EXITED':<8} {health:<10} "
            f"restarts {restarts:<3} {process['log']}"
        )
    return 0 if healthy else 3


def cmd_demo(run_dir: Path) -> int:
    from tools.launcher.demo import run_demo

    platform = Platform(run_dir)
    print("starting the platform on the embedded defaults ...", flush=True)
    try:
        platform.start()
    except StartFailed as exc:
        print(exc, file=sys.stderr)
        return 1
    try:
        return run_demo(str(platform.describe()["gateway_url"]))
    finally:
        platform.stop()
        print("platform stopped cleanly")


COMMANDS = {"run": cmd_run, "up": cmd_up, "down": cmd_down, "status": cmd_status, "demo": cmd_demo}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.launcher",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("command", choices=sorted(COMMANDS))
    parser.add_argument(
        "--run-dir",
        type=Path,
        default=None,
        help="state and logs folder (default .run/, or HRI_RUN_DIR)",
    )
    args = parser.parse_args(argv)
    configure_logging("launcher", os.environ.get("HRI_LOG_LEVEL", "warning"))
    return COMMANDS[args.command](args.run_dir or default_run_dir())
