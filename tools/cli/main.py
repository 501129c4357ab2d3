"""The `clipnav` command: choose the GL backend once, then parse and dispatch.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, so :func:`main` configures GL
before it imports :mod:`tools.cli.commands` (which imports the simulator, torch and
open_clip). Before that import too, :func:`~tools.cli.weights_gate.gate` checks that
the CLIP weights a command needs are cached or downloadable, so that a first run without
network fails in about a second, in one line.
"""

from __future__ import annotations

import sys

from clipnav.sim import gl
from clipnav.sim.errors import ClipNavError, RenderError
from clipnav.sim.gl import GLSettingError
from clipnav.tools.cli.weights_gate import command_of, gate


def main(argv: list[str] | None = None) -> int:
    # Before anything imports mujoco; a failure is reported, with the Debian packages to
    # install, when a renderer is first made (or in a command's preflight).
    args = sys.argv[1:] if argv is None else argv
    command = next((f" {x}" for x in args if not x.startswith("-")), "")
    try:
        gl.configure()
    except GLSettingError as exc:  # mujoco cannot even be imported with this setting
        print(f"clipnav{command}: error: {exc}", file=sys.stderr)
        return 2
    except RenderError:
        pass  # no backend: reported in a command's preflight or at the first renderer
    try:
        gate(args)  # CLIP weights neither cached nor downloadable: fail before torch loads
    except ClipNavError as exc:
        print(f"clipnav {command_of(args)}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    if command_of(args) == "doctor":  # its modules import no simulator, torch or open_clip
        from clipnav.tools.cli.doctor import doctor_parser as build_parser
    else:
        from clipnav.tools.cli.commands import build_parser  # mujoco: after gl.configure()
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return int(a.func(a))
    except ClipNavError as exc:
        print(f"clipnav {a.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # an OS refusal no check foresaw (disk full mid-run...)
        where = f" {exc.filename}" if exc.filename else ""
        print(
            f"clipnav {a.command}: error: cannot use{where}: {exc.strerror or exc}", file=sys.stderr
        )
        return 2
    except KeyboardInterrupt:
        print(
            "interrupted; finished episodes are saved, re-run the same command to resume",
            file=sys.stderr,
        )
        return 130


def one_line(text: str) -> str:
    """An error message on one line (the lines of a longer one joined with "; ")."""
    return "; ".join(line.strip() for line in text.strip().splitlines() if line.strip())


if __name__ == "__main__":
    sys.exit(main())
