"""The CLIP weights check of the command line, run before torch, open_clip or mujoco loads."""

from __future__ import annotations

from pathlib import Path

import pytest
from clipnav.navigator.spec import NAVIGATORS, NavigatorSpec
from clipnav.tools.cli.bench import BENCH
from clipnav.tools.cli.commands import build_parser
from clipnav.tools.cli.grounding import train_config
from clipnav.tools.cli.help import subcommands
from clipnav.tools.cli.navigator_args import navigator_spec
from clipnav.tools.cli.weights_gate import (
    CLIP_NAVIGATORS,
    GATED,
    NAVIGATOR_DEFAULT,
    SCORER_DEFAULT,
    command_of,
    weights_of,
)
from clipnav.tools.grounding.config import TrainConfig
from clipnav.tools.perf.floors import BenchConfig

from tests.offline import run_guarded

TAG = "laion2b_s34b_b79k"
REPO = "laion/CLIP-ViT-B-32-laion2B-s34B-b79K"


def test_the_defaults_are_those_of_the_configs() -> None:
    spec, bench, train = NavigatorSpec(), BenchConfig(), TrainConfig()
    assert (spec.navigator, spec.scorer) == (NAVIGATOR_DEFAULT, SCORER_DEFAULT)
    assert (GATED["run"].model_default, GATED["run"].weights_default) == (
        spec.clip_model,
        spec.clip_pretrained,
    )
    assert set(CLIP_NAVIGATORS) == set(NAVIGATORS) - {"random"}
    assert (GATED["bench"].model_default, GATED["bench"].weights_default) == (
        bench.clip_model,
        bench.clip_pretrained,
    )
    assert (GATED["grounding-train"].model_default, GATED["grounding-train"].weights_default) == (
        train.model,
        train.init,
    )


def test_the_required_options_are_those_of_the_parsers() -> None:
    parsers = dict(subcommands(build_parser()))
    for command, gated in GATED.items():
        actions = parsers[command]._actions
        groups = [
            tuple(x.option_strings[-1] for x in g._group_actions)
            for g in parsers[command]._mutually_exclusive_groups
            if g.required
        ]
        alone = [(x.option_strings[-1],) for x in actions if x.required and x.option_strings]
        assert sorted(gated.required) == sorted(groups + alone), command


def test_no_other_option_of_a_gated_command_makes_the_gate_unsure() -> None:
    """Each option the gate does not read, added to a command line, leaves its answer."""
    parsers = dict(subcommands(build_parser()))
    lines = {"run": RUN, "eval": EVAL, "bench": ["bench"], "grounding-train": TRAIN}
    for command, argv in lines.items():
        expected = weights_of(argv)
        assert expected is not None
        for action in parsers[command]._actions:
            for option in action.option_strings:
                gated = GATED[command]
                read = (*gated.flags, *gated.folders, *gated.files, "--help")
                if option.startswith("--") and option not in read:
                    assert weights_of([*argv, option]) == expected, option


def full_parser_weights(argv: list[str]) -> tuple[str, str | None] | None:
    """What the command's own parser makes of ``argv``: the CLIP it loads (None: none)."""
    a = build_parser().parse_args(argv)
    if a.command in ("run", "eval"):
        spec = navigator_spec(a)
        return (spec.clip_model, spec.clip_pretrained) if spec.uses_clip else None
    if a.command == "bench":
        bench = BENCH.build(a)
        return bench.clip_model, bench.clip_pretrained
    train = train_config(a)
    return train.model, train.init


HERE = str(Path(__file__).resolve().parent)
"""A folder that exists, standing for a scene directory and grounding data."""
RUN = ["run", "--scene", HERE, "--episode", "e0"]
EVAL = ["eval", "--scene", HERE, "--out", "R"]
TRAIN = ["grounding-train", "--data", HERE, "--out", "O"]


@pytest.mark.parametrize(
    "argv",
    [
        RUN,
        [*RUN, "--navigator", "clip-nav"],
        [*RUN, "--navigator", "random"],
        [*RUN, "--scorer", "semantic"],
        [*RUN, "--scorer=semantic", "--navigator", "value-map"],
        [*RUN, "--clip-model", "ViT-B-16", "--clip-pretrained", "openai"],
        [*RUN, "--clip-pretrained=model.pt", "--seed", "3"],
        EVAL,
        [*EVAL, "--workers", "2", "--navigator", "value-map", "--episodes", "1"],
        [*EVAL, "--scene", HERE, "--scorer", "clip", "--clip-model", "hf-hub:org/repo"],
        [*EVAL, "--episodes-file", __file__],
        ["eval", "--benchmark", HERE, "--out", "R"],
        ["bench"],
        ["bench", "--clip-pretrained", TAG, "--out", "b.json"],
        TRAIN,
        [*TRAIN, "--model", "ViT-B-32", "--init", TAG],
    ],
)
def test_the_gate_reads_the_command_line_as_its_parser(argv: list[str]) -> None:
    assert weights_of(argv) == full_parser_weights(argv)


@pytest.mark.parametrize(
    "argv",
    [
        [*RUN, "--clip-pre", "openai"],  # an abbreviation: the full parser may expand it
        [*RUN, "--scor=semantic"],
        [*RUN, "-h"],
        [*RUN, "--help"],
        [*RUN, "--", "x"],
        [*RUN, "--clip-pretrained"],  # no value: the full parser says so
        [*RUN, "--navigatr", "random"],  # misspelt: the full parser suggests --navigator
        [*RUN, "--navigator", "clipnav"],  # not a navigator: the full parser says so
        ["run", "--scene", HERE],  # --episode missing
        ["run", "--scene", "nowhere", "--episode", "e0"],  # the command says it is missing
        ["run", "--scene", __file__, "--episode", "e0"],  # a file: the command says so
        [*RUN, "--episodes-file", HERE],  # a folder: the command says so
        [*EVAL, "--scene", "nowhere"],
        ["eval", "--benchmark", "nowhere", "--out", "R"],
        ["grounding-train", "--data", "nowhere", "--out", "O", "--init", TAG],
        ["eval", "--out", "R"],  # neither --scene nor --benchmark
        ["grounding-train", "--out", "O", "--model", "ViT-B-32", "--init", TAG],  # no --data
        ["--version", "run"],
        ["demo"],  # falls back to a grounder or the oracle: not gated
        ["apartment", "--seed", "0", "--out", "A"],
        [],
    ],
)
def test_the_gate_leaves_what_it_cannot_read_to_the_command(argv: list[str]) -> None:
    assert weights_of(argv) is None


def test_command_of() -> None:
    assert command_of(["eval", "--scene", "S"]) == "eval"
    assert command_of(["--version"]) is None
    assert command_of([]) is None


# -- the real command, in a process of its own, on a machine without network -----------------
@pytest.mark.parametrize(
    ("command", "hub_offline"),
    [
        (["run", "--scene", "{scene}", "--episode", "house_000", "--navigator", "clip-nav"], True),
        (["run", "--scene", "{scene}", "--episode", "house_000", "--navigator", "clip-nav"], False),
        (["eval", "--scene", "{scene}", "--out", "{out}"], False),
        (["bench", "--clip-pretrained", TAG, "--out", "{out}/bench.json"], True),
        (["grounding-train", "--data", "{scene}", "--out", "{out}", "--model", "ViT-B-32",
          "--init", TAG], True),
    ],
)  # fmt: skip
def test_a_first_run_without_network_fails_in_one_line_before_torch_loads(
    tmp_path: Path, command: list[str], hub_offline: bool
) -> None:
    """The default CLIP scorer (or a tag), an empty cache, no network: exit 2, one line
    naming what was looked for, where, and the three ways on; no traceback, no results
    directory; torch, open_clip and mujoco never imported; a connection tried only to
    ask the hub (none with HF_HUB_OFFLINE set). The speed: docs/SPEED.md."""
    scene, out = tmp_path / "scene", tmp_path / "results"
    scene.mkdir()
    args = [a.format(scene=scene, out=out) for a in command]
    rc, output, seen = run_guarded(args, tmp_path, hub_offline)
    assert rc == 2, output
    [line] = output.splitlines()
    why = (
        "HF_HUB_OFFLINE is set"
        if hub_offline
        else "no connection to huggingface.co:443: network unreachable (test guard)"
    )
    assert line.startswith(
        f"clipnav {command[0]}: error: CLIP weights ViT-B-32/{TAG} are not cached and cannot "
        f"be downloaded ({why}): looked for hub repo {REPO} (open_clip_model.safetensors or "
        f"open_clip_pytorch_model.bin) in {tmp_path / 'home' / 'hf' / 'hub'}. Ways on: "
        "--scorer semantic"
    )
    assert "--clip-pretrained PATH" in line and "clipnav grounding-train" in line
    assert "Traceback" not in output
    assert not out.exists()
    assert seen["heavy"] == []
    assert seen["tried"] == ([] if hub_offline else [["huggingface.co", 443]])
