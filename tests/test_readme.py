"""The README's shell blocks run as written, in a temporary directory.

Every fenced block of README.md names its language. Each command of a ``bash`` block is
either run (in this process, through ``clipnav``'s ``main``) or skipped by the rule below,
and the test says which. Run: the quick commands (``apartment``, ``render``, ``run``,
``eval`` with ``--episodes`` of at most 2, ``summarize``, ``breakdown``,
``breakdown-report``, ``doctor``, and any ``--help``). Skipped, with the reason in
:data:`SKIPPED`: what installs software, runs the whole test suite, loads or downloads
CLIP weights, or opens a window. Any other command fails the test, so that a new README
command gets a rule.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from clipnav.tools.cli.commands import build_parser
from clipnav.tools.cli.help import subcommands
from clipnav.tools.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CLIPNAV = ".venv/bin/clipnav"
QUICK = {"apartment", "render", "run", "eval", "summarize", "breakdown", "breakdown-report"}
SKIPPED = {
    "./setup.sh": "installs Debian packages, torch and clipnav",
    ".venv/bin/python -m pytest": "the whole test suite",
    "demo": "loads CLIP's weights (or looks for them on the network)",
    "replay": "opens the Rerun viewer, a window",
}
MAX_EVAL_EPISODES = 2
MAX_LINES = 200


def fenced_blocks(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block, in order."""
    return [
        (m.group(1), m.group(2)) for m in re.finditer(r"^```(\S*)\n(.*?)^```", text, re.M | re.S)
    ]


def shell_commands(body: str) -> list[str]:
    """The commands of a shell block: continuation lines joined, comments left out."""
    joined = re.sub(r"\\\n\s*", " ", body)
    return [ln.strip() for ln in joined.splitlines() if ln.strip() and not ln.startswith("#")]


def rule(command: str) -> tuple[str, str]:
    """("run", argv as one string) or ("skip", why) for one README command."""
    for prefix, why in SKIPPED.items():
        if command.startswith(prefix):
            return "skip", why
    if not command.startswith(CLIPNAV + " "):
        raise AssertionError(f"no rule for README command {command!r}")
    argv = shlex.split(command)[1:]
    name = argv[0]
    if name in SKIPPED:
        return "skip", SKIPPED[name]
    if "--help" in argv:
        return "run", command
    if name == "doctor":
        known = {n for n, _ in subcommands(build_parser())}
        return ("run", command) if "doctor" in known else ("skip", "no doctor command yet")
    if name not in QUICK:
        raise AssertionError(f"no rule for README command {command!r}")
    if name == "eval":
        n = argv[argv.index("--episodes") + 1] if "--episodes" in argv else "all"
        if not (n.isdigit() and int(n) <= MAX_EVAL_EPISODES):
            raise AssertionError(f"README eval must be short (--episodes <= 2): {command!r}")
    return "run", command


def test_readme_is_short_and_every_block_names_its_language() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= MAX_LINES
    blocks = fenced_blocks(text)
    assert blocks and all(lang in ("bash", "python", "text") for lang, _ in blocks), [
        lang for lang, _ in blocks
    ]


def test_rules_run_the_quick_commands_and_skip_the_slow_ones() -> None:
    assert rule("./setup.sh") == ("skip", SKIPPED["./setup.sh"])
    assert rule(".venv/bin/clipnav demo")[0] == "skip"
    assert rule(".venv/bin/clipnav run --help")[0] == "run"
    with pytest.raises(AssertionError, match="must be short"):
        rule(".venv/bin/clipnav eval --scene s --episodes 50 --out r")
    with pytest.raises(AssertionError, match="no rule"):
        rule(".venv/bin/clipnav bench")


def test_readme_shell_blocks_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    blocks = fenced_blocks(README.read_text())
    commands = [c for lang, body in blocks if lang == "bash" for c in shell_commands(body)]
    shutil.copytree(ROOT / "tests" / "data", tmp_path / "tests" / "data")
    monkeypatch.chdir(tmp_path)
    ran, outputs = [], {}
    for command in commands:
        kind, what = rule(command)
        if kind == "skip":
            print(f"skipped: {command}  ({what})")
            continue
        argv = shlex.split(command)[1:]
        try:
            rc = main(argv)
        except SystemExit as exit_:  # --help
            rc = int(exit_.code or 0)
        captured = capsys.readouterr()
        assert rc == 0, f"{command}\n{captured.err[-2000:]}"
        outputs[command] = captured.out
        ran.append(argv[0])
    assert set(ran) >= QUICK, f"the README runs no {sorted(QUICK - set(ran))}"
    runs = [out for c, out in outputs.items() if shlex.split(c)[1] == "run" and "--help" not in c]
    run_out = runs[0]
    printed = run_out.splitlines()
    assert any(ln.startswith("outcome: ") for ln in printed)
    # the README shows what `run` prints: every line it shows is printed, in order
    shown = [ln for ln in _shown_run_output(README.read_text()) if ln.strip() != "..."]
    assert [ln for ln in shown if ln not in printed] == []
    positions = [printed.index(ln) for ln in shown]
    assert positions == sorted(positions)


def _shown_run_output(text: str) -> list[str]:
    after = text.split("`run` prints:", 1)[1]
    match = re.search(r"```text\n(.*?)```", after, re.S)
    assert match is not None, "the README shows no `run` output"
    return match.group(1).splitlines()
