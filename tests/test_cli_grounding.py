"""The grounding commands and `--clip-pretrained RUN` through the `clipnav` parser."""

from __future__ import annotations

import json

import pytest
from clipnav.navigator.scorers.precision import precision_choice
from clipnav.sim.errors import ConfigError
from clipnav.tools.cli.commands import build_parser, navigator_spec
from clipnav.tools.cli.main import main

from tests.grounding_fixtures import write_tiny_config, write_tiny_data


def test_train_then_navigate_with_the_stored_thresholds(tmp_path, capsys):
    data = write_tiny_data(tmp_path / "data")
    cfg = write_tiny_config(tmp_path / "tiny.json")
    run = tmp_path / "run"
    argv = ["grounding-train", "--data", str(data), "--out", str(run), "--model", str(cfg)]
    assert main([*argv, "--steps", "2", "--batch", "8", "--no-progress"]) == 0
    assert "2 steps, 16 samples" in capsys.readouterr().out
    assert json.loads((run / "card.json").read_text())["steps"] == 2
    (run / "thresholds.json").write_text(
        json.dumps(
            {
                "kgs_threshold": 0.71,
                "ac_threshold": 0.83,
                "sgs_threshold": 0.3,
                "ac_thresholds": {"plant": 0.9, "bed": 0.8},
            }
        )
    )
    parser = build_parser()
    spec = navigator_spec(
        parser.parse_args(["eval", "--benchmark", "b", "--out", "o", "--clip-pretrained", str(run)])
    )
    assert spec.clip_model == str(run / "model.json") and spec.clip_pretrained == str(run)
    assert (spec.clipnav.kgs_threshold, spec.clipnav.ac_threshold) == (0.71, 0.83)
    assert spec.clipnav.sgs_threshold == 0.3
    assert spec.clipnav.ac_thresholds == ()  # one activity threshold unless asked
    evaluate = ["eval", "--benchmark", "b", "--out", "o", "--clip-pretrained", str(run)]
    assert "object_thresholds" not in spec.to_json()  # results made before it still resume
    assert "ac_thresholds" not in spec.to_json()["clipnav"]
    spec = navigator_spec(parser.parse_args([*evaluate, "--object-thresholds"]))
    assert spec.clipnav.ac_thresholds == (("bed", 0.8), ("plant", 0.9))
    assert spec.to_json()["clipnav"]["ac_thresholds"] == (("bed", 0.8), ("plant", 0.9))
    spec = navigator_spec(parser.parse_args([*evaluate, "--ac-threshold", "0.5"]))
    assert (spec.clipnav.kgs_threshold, spec.clipnav.ac_threshold) == (0.71, 0.5)  # flag wins
    with pytest.raises(ConfigError, match="--object-thresholds and --ac-threshold exclude"):
        navigator_spec(
            parser.parse_args([*evaluate, "--object-thresholds", "--ac-threshold", "0.5"])
        )
    with pytest.raises(ConfigError, match="--object-thresholds needs a grounder run directory"):
        navigator_spec(
            parser.parse_args(["eval", "--benchmark", "b", "--out", "o", "--object-thresholds"])
        )
    (run / "thresholds.json").write_text(
        json.dumps(
            {"ac_threshold": 0.83, "candidate_threshold": 0.8, "ac_thresholds": {"bed": 0.8}}
        )
    )
    value_map = [*evaluate, "--navigator", "value-map", "--object-thresholds"]
    with pytest.raises(
        ConfigError,
        match=r"--object-thresholds changes nothing for the value map with --confirm fused: "
        r"it takes targets at the candidate threshold \(0.8,",
    ):
        navigator_spec(parser.parse_args(value_map))
    spec = navigator_spec(parser.parse_args([*value_map, "--confirm", "frame"]))
    assert spec.clipnav.ac_thresholds == (("bed", 0.8),)  # the frame rule reads them
    assert spec.policy_config.activity_threshold("make the bed") == 0.8
    (run / "thresholds.json").write_text(json.dumps({"ac_threshold": 0.83}))
    with pytest.raises(ConfigError, match="stores no per-object activity thresholds; calibrate"):
        navigator_spec(parser.parse_args([*evaluate, "--object-thresholds"]))
    plain = navigator_spec(parser.parse_args(["eval", "--benchmark", "b", "--out", "o"]))
    policy = plain.policy_config  # the paper's activity threshold when none is given
    assert (policy.kgs_threshold, policy.ac_threshold) == (0.6, 0.6)
    capsys.readouterr()
    here = precision_choice("auto").precision  # what eval scores at on this machine
    other = "int8" if here != "int8" else "fp32"
    (run / "thresholds.json").write_text(json.dumps({"ac_threshold": 0.83, "precision": other}))
    navigator_spec(parser.parse_args(evaluate))
    assert capsys.readouterr().err == (
        f"clipnav: {run}: its thresholds were calibrated scoring at {other}, this run scores "
        f"at {here}; to calibrate at {here}: clipnav grounding-calibrate --model {run} "
        f"--data DATA --precision {here}, then the stop threshold again (docs/NAVIGATION.md)\n"
    )
    navigator_spec(parser.parse_args([*evaluate, "--clip-precision", other]))  # as calibrated
    (run / "thresholds.json").write_text(json.dumps({"ac_threshold": 0.83}))  # says nothing
    navigator_spec(parser.parse_args(evaluate))
    assert capsys.readouterr().err == ""


def test_the_defaults_are_the_recipe_and_minutes_replace_its_steps():
    from clipnav.tools.cli.grounding import train_config

    parser = build_parser()
    base = ["grounding-train", "--data", "d", "--out", "r"]
    config = train_config(parser.parse_args(base))
    assert (config.steps, config.minutes, config.batch) == (3118, None, 128)
    assert (config.pose_groups, config.exclude_true) == (0.0, False)
    timed = train_config(parser.parse_args([*base, "--minutes", "2"]))
    assert (timed.steps, timed.minutes) == (None, 2.0)
    flags = ["--steps", "10", "--pose-groups", "0.5", "--exclude-true"]
    plain = train_config(parser.parse_args([*base, *flags]))
    assert (plain.steps, plain.pose_groups, plain.exclude_true) == (10, 0.5, True)


def test_both_budgets_are_refused(tmp_path, capsys):
    data = write_tiny_data(tmp_path / "data")
    argv = [
        "grounding-train",
        "--data",
        str(data),
        "--out",
        str(tmp_path / "r"),
        "--minutes",
        "1",
        "--steps",
        "2",
    ]
    assert main(argv) == 2
    assert "give exactly one of minutes and steps" in capsys.readouterr().err


def test_empty_data_directory_is_a_clear_error(tmp_path, capsys):
    argv = ["grounding-train", "--data", str(tmp_path), "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    assert "holds no grounding data (no manifest.json)" in capsys.readouterr().err


def test_demo_falls_back_to_a_trained_grounder_then_to_the_oracle(tmp_path):
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.cli.demo import fallback

    spec = NavigatorSpec()
    oracle, line = fallback(spec, tmp_path / "none")
    assert oracle.scorer == "semantic"
    assert "SEMANTIC ORACLE" in line and "clipnav grounding-train --data" in line
    data = write_tiny_data(tmp_path / "data")
    run = tmp_path / "grounder"
    cfg = write_tiny_config(tmp_path / "tiny.json")
    argv = ["grounding-train", "--data", str(data), "--out", str(run), "--model", str(cfg)]
    assert main([*argv, "--steps", "1", "--batch", "8", "--no-progress"]) == 0
    (run / "thresholds.json").write_text('{"kgs_threshold": 0.7, "ac_threshold": 0.9}')
    learned, line = fallback(spec, run, explicit={"ac_threshold"})
    assert line.startswith("CLIP weights ViT-B-32/laion2b_s34b_b79k could not be loaded")
    assert f"running the LEARNED grounder {run} instead" in line and "'data'" in line
    assert (learned.scorer, learned.clip_pretrained) == ("clip", str(run))
    assert (learned.clipnav.kgs_threshold, learned.policy_config.ac_threshold) == (0.7, 0.6)


def test_through_doors_is_on_by_default_and_can_be_turned_off():
    from clipnav.tools.cli.grounding import TRAIN

    parser = build_parser()
    argv = ["grounding-train", "--data", "d", "--out", "o", "--steps", "1"]
    assert TRAIN.build(parser.parse_args(argv)).through_doors is True
    assert TRAIN.build(parser.parse_args([*argv, "--no-through-doors"])).through_doors is False


@pytest.mark.parametrize(
    ("native", "want", "autocast"),
    [
        (True, "bf16", "autocast"),
        (False, "fp32", "nullcontext"),
    ],
)
def test_grounding_train_defaults_to_bf16_only_where_it_is_native(
    tmp_path, monkeypatch, capsys, native, want, autocast
):
    from clipnav.navigator.scorers import capability
    from clipnav.tools.grounding import train as train_mod

    cpu = capability.CpuCapabilities(native, True, ("amx_bf16",) if native else (), "CPU X")
    monkeypatch.setattr(capability, "probe_cpu", lambda: cpu)
    contexts = []

    def recording(precision, device="cpu"):
        ctx = real(precision, device)
        contexts.append((precision, type(ctx).__name__))
        return ctx

    real = train_mod.training_autocast
    monkeypatch.setattr(train_mod, "training_autocast", recording)
    data = write_tiny_data(tmp_path / "data")
    cfg = write_tiny_config(tmp_path / "tiny.json")
    run = tmp_path / "run"
    argv = ["grounding-train", "--data", str(data), "--out", str(run), "--model", str(cfg)]
    assert main([*argv, "--steps", "1", "--batch", "8", "--threads", "1", "--no-progress"]) == 0
    assert contexts == [("auto", autocast)]  # the one step ran at the chosen precision
    card = json.loads((run / "card.json").read_text())
    assert card["config"]["precision"] == "auto" and card["precision"] == want
    assert card["precision_reason"] == (
        "auto: bf16 is native on this CPU (amx_bf16)"
        if native
        else "auto: bf16 is emulated on this CPU (no AMX-BF16 / AVX512-BF16)"
    )
    machine = card["machine"]
    assert machine["cpu"] == "CPU X" and machine["threads"] == 1
    assert machine["threads_reason"] == "asked for"
    assert "--scorer clip --clip-pretrained" in capsys.readouterr().out


def test_grounding_train_precision_flag_and_help():
    parser = build_parser()
    argv = ["grounding-train", "--data", "d", "--out", "o", "--steps", "1"]
    from clipnav.tools.cli.grounding import TRAIN

    assert TRAIN.build(parser.parse_args(argv)).precision == "auto"
    assert TRAIN.build(parser.parse_args([*argv, "--precision", "fp32"])).precision == "fp32"
    text = parser._subparsers._group_actions[0].choices["grounding-train"].format_help()
    assert "{auto,bf16,fp32}" in text and "faster" not in text and "slower than one" not in text
    with pytest.raises(ConfigError, match="precision must be 'auto', 'bf16' or 'fp32'"):
        from clipnav.tools.grounding.config import TrainConfig

        TrainConfig(precision="int8")  # type: ignore[arg-type]


def test_steps_help_names_the_recipe_default():
    from clipnav.tools.grounding.config import RECIPE_STEPS

    parser = build_parser()
    text = parser._subparsers._group_actions[0].choices["grounding-train"].format_help()
    flat = " ".join(text.split())
    assert f"(default: the recipe's {RECIPE_STEPS}, unless --minutes is given)" in flat
    assert "(default: none)" not in flat.split("--steps STEPS", 2)[-1].split("--batch")[0]
