"""``dreamer-lvs replay``: open a run's Rerun recordings in the native viewer, or serve the
web viewer on 127.0.0.1, laid out by the recordings' blueprint (``recording.py``)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from dreamer_lvs.recording import APP_ID, FOLDER, RRD_MAGIC, blueprint


def recording_files(paths: Sequence[str]) -> list[list[Path]]:
    """The ``.rrd`` files of each argument (a run folder or a file), in order.

    Raises:
        ValueError: a path that does not exist, a folder without recordings, or a file
            that is not a Rerun recording (one line each).
    """
    groups = []
    for text in paths:
        path = Path(text)
        if not path.exists():
            raise ValueError(f"'{text}' does not exist")
        if path.is_dir():
            files = sorted((path / FOLDER).glob("*.rrd")) or sorted(path.glob("*.rrd"))
            if not files:
                raise ValueError(
                    f"'{text}' holds no recordings (no {FOLDER}/*.rrd; train with "
                    "record.every > 0 or run 'dreamer-lvs eval RUN_DIR --record')"
                )
        else:
            with open(path, "rb") as f:
                head = f.read(len(RRD_MAGIC))
            if head != RRD_MAGIC:
                raise ValueError(f"'{text}' is not a Rerun recording (.rrd)")
            files = [path]
        groups.append(files)
    return groups


def latest_tag(files: Sequence[Path]) -> str | None:
    """The evaluation tag of the last ``eval-{tag}.rrd`` file name, if any."""
    tags = sorted(f.stem[len("eval-") :] for f in files if f.stem.startswith("eval-"))
    return tags[-1] if tags else None


# Headless Chromium flags under which the web viewer renders here (software WebGL).
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
)


def rerun_binary() -> str:
    """The ``rerun`` viewer executable that the rerun-sdk wheel ships (``rerun_cli/rerun``;
    the ``rerun`` script on PATH is a Python wrapper that would outlive a terminate)."""
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / ("rerun.exe" if os.name == "nt" else "rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return str(binary)
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    found = shutil.which("rerun", path=path)
    if found is None:
        raise ValueError("the rerun viewer binary is not installed (pip install rerun-sdk)")
    return found


def has_display() -> bool:
    """A native viewer can open: a display is set and the ``rerun`` binary is there."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    try:
        rerun_binary()
    except ValueError:
        return False
    return True


def web_url(port: int, grpc_port: int) -> str:
    """The web viewer's address, connected to the recordings' gRPC server."""
    return f"http://127.0.0.1:{port}/?url=rerun%2Bhttp://127.0.0.1:{grpc_port}/proxy"


def viewer_command(
    files: Sequence[Path], blueprint_file: Path | None, web: bool, port: int, grpc_port: int
) -> list[str]:
    """The ``rerun`` command line that shows ``files`` (native, or the web viewer on
    127.0.0.1)."""
    cmd = [rerun_binary()]
    if web:
        cmd += [
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(port),
            "--port",
            str(grpc_port),
        ]
    cmd += [str(f) for f in files]
    if blueprint_file is not None:
        cmd.append(str(blueprint_file))
    return cmd


def replay(
    paths: Sequence[str],
    episode: int | None = None,
    web: bool = False,
    port: int = 9090,
    grpc_port: int = 9876,
    out=sys.stdout,
) -> int:
    """Open the recordings of ``paths`` in the native viewer, or serve the web viewer on
    127.0.0.1 (``web``, or no display), until the viewer exits or Ctrl-C / SIGTERM."""
    groups = recording_files(paths)
    files = [f for group in groups for f in group]
    web = web or not has_display()
    with tempfile.TemporaryDirectory(prefix="dreamer-lvs-replay-") as tmp:
        blueprint_file = None
        tag = latest_tag(files)
        if episode is not None and tag is not None:
            blueprint_file = Path(tmp) / "episode.rbl"
            blueprint(tag, episode).save(APP_ID, blueprint_file)
        cmd = viewer_command(files, blueprint_file, web, port, grpc_port)
        env = dict(os.environ)
        env.setdefault("RERUN_ANALYTICS", "off")
        proc = subprocess.Popen(cmd, env=env)
        previous = signal.signal(signal.SIGTERM, lambda *_: proc.terminate())
        try:
            if web:
                print(
                    f"web viewer: {web_url(port, grpc_port)}  ({len(groups)} run(s), "
                    f"{len(files)} file(s); Ctrl-C to stop)",
                    file=out,
                    flush=True,
                )
            code = proc.wait()
        except KeyboardInterrupt:
            proc.terminate()
            code = 0
        finally:
            signal.signal(signal.SIGTERM, previous)
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    proc.kill()
            time.sleep(0)
    return 0 if code in (0, -signal.SIGTERM) else code
