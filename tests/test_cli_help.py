"""`clipnav` help and parse errors (tools/cli/help.py): descriptions, examples, defaults,
choices, and one-line errors that suggest the nearest valid value."""

from __future__ import annotations

import argparse

import pytest
from clipnav.tools.cli.commands import build_parser
from clipnav.tools.cli.help import COMMANDS, Parser, option_help, subcommands, suggest
from clipnav.tools.cli.main import main


def _help(capsys: pytest.CaptureFixture[str], *command: str) -> str:
    with pytest.raises(SystemExit) as e:
        main([*command, "--help"])
    assert e.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse wraps lines: compare words


def _error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as e:
        main(list(argv))
    assert e.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, lines  # one line, no usage dump
    return lines[0]


def test_every_subcommand_has_a_description_and_an_example() -> None:
    for name, parser in subcommands(build_parser()):
        assert parser.description, name
        assert parser.epilog and parser.epilog.startswith("example:\n  clipnav "), name
        if name in COMMANDS:
            assert parser.epilog.split("\n", 1)[1].strip() == COMMANDS[name][1]
            assert COMMANDS[name][1].startswith(f"clipnav {name}")


def test_help_shows_defaults_and_choices(capsys: pytest.CaptureFixture[str]) -> None:
    run = _help(capsys, "run")
    assert run.startswith("usage: clipnav run")
    assert "Run one episode: its breakdown, one row per decision" in run
    assert "example: clipnav run --scene scenes/apartment_A_0000" in run
    assert "(default: seq-clip-nav)" in run and "(default: clip)" in run
    assert "--navigator {random,clip-nav,seq-clip-nav,value-map}" in run
    assert "--seed SEED default: 0" in run
    assert "(default: 0.6, or the stored threshold of a grounder run" in run
    assert "--episodes EPISODES also write K REVERIE-style episodes (default: 0)" in _help(
        capsys, "apartment"
    )
    report = _help(capsys, "breakdown-report")
    assert "--method METHOD keyphrase method" in report
    assert "(choices: prepositions, steps, llm; default: steps)" in report


def test_option_help_appends_default_and_hidden_choices() -> None:
    p = argparse.ArgumentParser()
    plain = p.add_argument("--n", type=int, default=3)
    hidden = p.add_argument("--m", choices=("a", "b"), metavar="M", default="a", help="mode")
    switch = p.add_argument("--flag", action="store_true", help="on")
    required = p.add_argument("--out", required=True, help="where")
    percent = p.add_argument("--p", default="50%", help="share")
    assert option_help(plain) == "default: 3"
    assert option_help(hidden) == "mode (choices: a, b; default: a)"
    assert option_help(switch) == "on" and option_help(required) == "where"
    assert option_help(percent) == "share (default: 50%%)"  # argparse %-formats help


def test_unknown_choice_is_one_line_with_a_suggestion(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert _error(capsys, "run", "--scene", "s", "--episode", "e", "--navigator", "clipnav") == (
        "clipnav run: error: argument --navigator: invalid choice 'clipnav'; did you mean "
        "'clip-nav'? (choose from random, clip-nav, seq-clip-nav, value-map) "
        "(see `clipnav run --help`)"
    )
    assert _error(capsys, "evl").startswith(
        "clipnav: error: unknown command 'evl'; did you mean 'eval'? (choose from apartment,"
    )
    assert _error(capsys, "episodes", "mak").startswith(
        "clipnav episodes: error: unknown command 'mak'; did you mean 'make'?"
    )
    far = _error(capsys, "run", "--scene", "s", "--episode", "e", "--scorer", "zzz")
    assert "invalid choice 'zzz'; (choose from clip, semantic)" in far


def test_unknown_option_and_missing_argument_are_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert _error(capsys, "run", "--scene", "s", "--episode", "e", "--navigatr", "random") == (
        "clipnav run: error: unrecognized arguments: --navigatr (did you mean --navigator?) "
        "random (see `clipnav run --help`)"
    )
    assert _error(capsys, "run", "--scene", "s") == (
        "clipnav run: error: the following arguments are required: --episode "
        "(see `clipnav run --help`)"
    )
    assert _error(capsys, "render", "--scene", "s", "--out", "o.png", "--pose", "-1,2,0") == (
        "clipnav render: error: argument --pose: expected one argument (a value that starts "
        "with '-' is written --option=VALUE) (see `clipnav render --help`)"
    )


def test_suggest_and_the_parser_class() -> None:
    assert suggest("seq-clipnav", ["clip-nav", "seq-clip-nav"]) == "seq-clip-nav"
    assert suggest("zzz", ["clip", "semantic"]) is None
    assert isinstance(build_parser(), Parser)
