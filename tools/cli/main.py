"""The `clipnav` command: choose the GL backend once, then parse and dispatch.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, so :func:`main` configures GL
before it imports :mod:`tools.cli.commands` (which imports the simulator).
"""

from __future__ import annotations

import contextlib
import sys

from clipnav.sim import gl
from clipnav.sim.errors import ClipNavError, RenderError


def main(argv: list[str] | None = None) -> int:
    # Before anything imports mujoco; a failure is reported, with the Debian packages to
    # install, when a renderer is first made.
    with contextlib.suppress(RenderError):
        gl.configure()
    from clipnav.tools.cli.commands import build_parser  # imports mujoco: after gl.configure()

    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return int(a.func(a))
    except ClipNavError as exc:
        print(f"clipnav {a.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "interrupted; finished episodes are saved, re-run the same command to resume",
            file=sys.stderr,
        )
        return 130


if __name__ == "__main__":
    sys.exit(main())
