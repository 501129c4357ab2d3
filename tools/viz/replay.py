"""`clipnav replay FILE.rrd`: open a recording in the Rerun viewer, bound to 127.0.0.1.

The viewer's gRPC server listens on 0.0.0.0:9876 unless told otherwise, so it is always
started with ``--bind 127.0.0.1``. Where no window can open (no display), the command
says how to watch the file instead and returns 1. This module runs the ``rerun`` binary
that rerun-sdk installs, after reading the file with rerun's own reader: a file that is
not a recording is refused, one whose writer stopped before the end (a killed run) is
reported as incomplete.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from clipnav.sim.errors import ClipNavError
from rerun.chunk import RrdReader

BIND = "127.0.0.1"
RRD_MAGIC = b"RRF2"
"""First bytes of an .rrd file written by the rerun-sdk releases clipnav supports."""
WEB_URL = "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy"


class ReplayError(ClipNavError):
    """The file to replay is missing or is not a Rerun recording, or no viewer is installed."""


def rerun_version() -> str:
    """The installed rerun-sdk version, e.g. ``0.46.1``."""
    try:
        return version("rerun-sdk")
    except PackageNotFoundError:
        return "unknown"


def install_hint() -> str:
    """``pip install rerun-sdk==X.Y.*`` for the installed version (viewer and SDK must match)."""
    v = rerun_version()
    if v == "unknown":
        return "pip install rerun-sdk"
    major_minor = ".".join(v.split(".")[:2])
    return f"pip install rerun-sdk=={major_minor}.*"


def is_complete(path: Path) -> bool:
    """Whether the recording at ``path`` ends with its footer (its writer finished it);
    ReplayError when rerun's reader finds no recording in it."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            stores = RrdReader(path).recordings()
        except Exception as exc:  # noqa: BLE001 - the reader raises several types
            raise ReplayError(f"{path} is not a readable Rerun recording: {exc}") from exc
    if not stores:
        size = path.stat().st_size
        raise ReplayError(
            f"{path} holds no complete recording ({size} bytes): it was cut off right after "
            "it was started; record it again"
        )
    return not any("footer" in str(w.message) for w in caught)


def check_recording(path: Path) -> Path:
    """``path`` if it is an existing ``.rrd`` file that starts like one, else ReplayError."""
    path = Path(path)
    if path.suffix != ".rrd":
        raise ReplayError(
            f"{str(path)!r} is not an .rrd file; record one with "
            "`clipnav run ... --rerun FILE.rrd` or `clipnav eval ... --rerun-dir DIR`"
        )
    if not path.is_file():
        raise ReplayError(f"no recording at {path}")
    with path.open("rb") as f:
        head = f.read(len(RRD_MAGIC))
    if head != RRD_MAGIC:
        raise ReplayError(f"{path} is not a Rerun recording (it starts with {head!r})")
    return path


def how_to_open(path: Path) -> str:
    """Where and how to watch ``path`` when this machine cannot show the viewer; the
    commands for this machine name the viewer binary by its full path (it is on PATH only
    while the venv is activated)."""
    try:
        viewer = viewer_executable()
        here = f"  viewer here: {viewer}\n"
    except ReplayError:
        viewer = "rerun"
        here = f"  no viewer installed here: {install_hint()}\n"
    return (
        f"To watch {path}:\n"
        f"{here}"
        f"  on a machine with a display ({install_hint()}):  rerun {path}\n"
        f"  or here, in a browser:  {viewer} --serve-web --bind {BIND} {path}\n"
        f"    then open {WEB_URL}\n"
        f"    (from another machine, forward the ports first: "
        f"ssh -L 9090:{BIND}:9090 -L 9876:{BIND}:9876 HOST)"
    )


def no_display_reason() -> str | None:
    """Why a native window cannot open here, or None if it may (macOS and Windows always)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


def viewer_executable() -> str:
    """The ``rerun`` binary shipped in the rerun-sdk wheel (package ``rerun_cli``), else
    the first ``rerun`` on PATH."""
    suffix = ".exe" if sys.platform.startswith("win") else ""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        binary = Path(spec.origin).parent / f"rerun{suffix}"
        if binary.is_file():
            return str(binary)
    found = shutil.which("rerun")
    if found is None:
        raise ReplayError(f"the Rerun viewer is not installed: {install_hint()}")
    return found


def replay(path: Path, *, spawn: bool = True) -> int:
    """Open ``path`` in the Rerun viewer (bound to 127.0.0.1) and wait until it closes.

    Prints the command it runs, the viewer binary by its full path. Returns the exit
    status: 0 when the viewer ran and closed normally; 1 when it could not start (the
    reason and :func:`how_to_open` go to stderr). With ``spawn=False`` it only checks the
    file and prints how to open it (0). Raises :class:`ReplayError` for a missing or
    non-.rrd file.
    """
    path = check_recording(path)
    if not is_complete(path):
        print(
            f"clipnav replay: warning: {path} is incomplete (no footer: the run that wrote it "
            "stopped before finishing it); the viewer shows what was written",
            file=sys.stderr,
        )
    if not spawn:
        print(how_to_open(path))
        return 0
    reason = no_display_reason()
    if reason is not None:
        print(f"clipnav replay: cannot open the Rerun viewer here ({reason}).", file=sys.stderr)
        print(how_to_open(path), file=sys.stderr)
        return 1
    command = [viewer_executable(), "--bind", BIND, str(path)]
    print(f"clipnav replay: running {' '.join(command)}", flush=True)
    with tempfile.TemporaryFile() as errors:
        try:
            proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=errors)
        except OSError as exc:
            print(f"clipnav replay: could not start {command[0]}: {exc}", file=sys.stderr)
            print(how_to_open(path), file=sys.stderr)
            return 1
        try:
            status = proc.wait()
        except KeyboardInterrupt:
            proc.terminate()
            proc.wait()
            return 130
        if status == 0:
            return 0
        errors.seek(0)
        text = re.sub(r"\x1b\[[0-9;]*m", "", errors.read().decode(errors="replace"))
        tail = text.strip().splitlines()[-3:]
    print(f"clipnav replay: the Rerun viewer exited with status {status}:", file=sys.stderr)
    for line in tail:
        print(f"  {line}", file=sys.stderr)
    print(how_to_open(path), file=sys.stderr)
    return 1
