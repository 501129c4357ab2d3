"""Training: the loss falls, kill-and-resume equals an uninterrupted run, the run loads
through the CLIP scorer, bad inputs fail clearly. Every run here lasts well under seconds."""

from __future__ import annotations

import contextlib
import json
import shutil

import numpy as np
import open_clip
import pytest
import torch
from clipnav.navigator.scorers.clip import ClipConfig
from clipnav.navigator.scorers.learned import LearnedRunError, load_run_scorer, run_thresholds
from clipnav.sim.errors import ConfigError
from clipnav.tools.grounding.model import build_model
from clipnav.tools.grounding.shards import load_data
from clipnav.tools.grounding.train import (
    Batcher,
    TrainConfig,
    TrainError,
    _math_attention,
    lr_at,
    make_optimizer,
    tokenizer_for,
    train,
    train_steps,
)

from tests.grounding_fixtures import write_tiny_config, write_tiny_data


def _config(tmp_path, **kw):
    cfg = write_tiny_config(tmp_path / "tiny.json")
    base = dict(model=str(cfg), minutes=None, steps=6, batch=8, checkpoint_every=3, threads=None)
    return TrainConfig(**{**base, **kw})


def test_twenty_steps_on_a_fixed_batch_lower_the_loss(tmp_path):
    data = load_data(write_tiny_data(tmp_path / "data", train_views=8, val_views=0))
    cfg_file = write_tiny_config(tmp_path / "m.json")
    torch.manual_seed(0)
    model = build_model(cfg_file, "m", None)
    tok = tokenizer_for(cfg_file, "m", None)
    batcher = Batcher(data, data.split_indices("train"), model, 32)
    rows = np.arange(8)
    images = batcher.images(rows, None)
    texts = tok(
        [f"the {c}" for c in ("sofa", "bed", "plant", "sink", "lamp", "tv", "fridge", "stove")]
    )
    loss_fn = open_clip.ClipLoss()

    def loss() -> float:
        with torch.no_grad():
            i, t, s = model(images, texts)[:3]
            return float(loss_fn(i, t, s))

    before = loss()
    config = TrainConfig(minutes=None, steps=20, batch=8, augment=False, threads=None, warmup=0.0)
    train_steps(
        model,
        torch.optim.AdamW(model.parameters(), lr=1e-3),
        batcher,
        config,
        {"step": 0, "elapsed": 0.0, "losses": []},
        tok,
    )
    model.eval()
    assert loss() < before - 0.3


def test_the_math_attention_kernel_gives_the_default_kernels_gradients(tmp_path):
    cfg_file = write_tiny_config(tmp_path / "m.json")
    torch.manual_seed(0)
    model = build_model(cfg_file, "m", None)
    model.train()
    images = torch.randn(4, 3, 32, 32)
    texts = tokenizer_for(cfg_file, "m", None)(["the sofa", "the bed", "the sink", "the lamp"])

    def grads(context):
        model.zero_grad()
        with context:
            i, t, s = model(images, texts)[:3]
            open_clip.ClipLoss()(i, t, s).backward()
        return torch.cat([p.grad.flatten() for p in model.parameters() if p.grad is not None])

    math, default = grads(_math_attention()), grads(contextlib.nullcontext())
    assert torch.allclose(math, default, rtol=1e-4, atol=1e-4)


def test_the_optimiser_is_fused_adamw_where_torch_has_it(tmp_path):
    model = build_model(write_tiny_config(tmp_path / "m.json"), "m", None)
    optimizer = make_optimizer(model, TrainConfig(lr=2e-3, weight_decay=0.05))
    assert isinstance(optimizer, torch.optim.AdamW)
    assert optimizer.defaults["lr"] == 2e-3
    assert [g["weight_decay"] for g in optimizer.param_groups] == [0.0, 0.05]
    assert optimizer.defaults.get("fused") is True  # CPU fused AdamW: torch >= 2.4


def test_kill_and_resume_equals_an_uninterrupted_run(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    config = _config(tmp_path)
    whole = train(data, tmp_path / "whole", config, progress=False)
    train(data, tmp_path / "split", config, progress=False, stop_at=3)  # "killed" after 3
    state = torch.load(tmp_path / "split" / "state.pt", weights_only=True)
    assert state["state"]["step"] == 3
    resumed = train(data, tmp_path / "split", config, progress=False)
    assert whole["steps"] == resumed["steps"] == 6
    a = torch.load(tmp_path / "whole" / "model.pt")
    b = torch.load(tmp_path / "split" / "model.pt")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert [v for _, v in state["state"]["losses"]] == [
        v
        for _, v in torch.load(tmp_path / "whole" / "state.pt", weights_only=True)["state"][
            "losses"
        ][:3]
    ]
    assert (tmp_path / "whole" / "loss.png").stat().st_size > 1000
    card = json.loads((tmp_path / "whole" / "card.json").read_text())
    assert card["kind"] == "learned" and card["val_views"] == 8
    assert set(card["validation"]) == {"room", "object", "object+colour", "activity"}


def test_batches_prepared_in_the_loop_train_the_same_model(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    config = _config(tmp_path, steps=3)
    train(data, tmp_path / "background", config, progress=False)  # workers=1, the default
    train(data, tmp_path / "inline", config, progress=False, workers=0)
    a = torch.load(tmp_path / "background" / "model.pt")
    b = torch.load(tmp_path / "inline" / "model.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_resume_with_another_config_is_refused(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    train(data, tmp_path / "run", _config(tmp_path), progress=False, stop_at=3)
    with pytest.raises(TrainError, match="holds a run started with"):
        train(data, tmp_path / "run", _config(tmp_path, lr=1e-4), progress=False)


def test_the_run_loads_through_the_clip_scorer_and_scores(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    train(data, tmp_path / "run", _config(tmp_path, steps=2), progress=False)
    scorer = load_run_scorer(ClipConfig(pretrained=str(tmp_path / "run")))
    assert scorer.name == "learned:run"

    class V:
        rgb = load_data(data).images[:4]

    scores = scorer.score(V(), ["the sofa", "the bed"])  # type: ignore[arg-type]
    assert scores.shape == (4, 2) and ((scores > 0) & (scores < 1)).all()
    assert run_thresholds(str(tmp_path / "run")) == {}
    (tmp_path / "run" / "thresholds.json").write_text('{"kgs_threshold": 0.7, "rule": "x"}')
    assert run_thresholds(str(tmp_path / "run")) == {"kgs_threshold": 0.7}


def test_checkpoint_of_another_architecture_is_a_clear_error(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    train(data, tmp_path / "run", _config(tmp_path, steps=1), progress=False)
    shutil.copytree(tmp_path / "run", tmp_path / "other")
    write_tiny_config(tmp_path / "other" / "model.json", width=64)
    with pytest.raises(
        LearnedRunError,
        match=r"model.pt does not fit the architecture in .*"
        r"model.json \(a checkpoint of another model\?\): size mismatch",
    ):
        load_run_scorer(ClipConfig(pretrained=str(tmp_path / "other")))
    (tmp_path / "other" / "model.pt").unlink()
    with pytest.raises(LearnedRunError, match=r"is not a grounder run: it lacks model.pt"):
        load_run_scorer(ClipConfig(pretrained=str(tmp_path / "other")))


def test_benchmark_style_data_is_not_trained_on(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    manifest = json.loads((data / "manifest.json").read_text())
    for s in manifest["scenes"]:
        s["split"] = "unseen"
    (data / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(TrainError, match=r"has no 'train' split \(it has \['unseen'\]\)"):
        train(data, tmp_path / "run", _config(tmp_path), progress=False)


def test_schedule_warms_up_then_decays():
    c = TrainConfig(lr=1e-3, warmup=0.1)
    assert lr_at(0.0, c) == 0.0
    assert lr_at(0.05, c) == pytest.approx(5e-4)
    assert lr_at(0.1, c) == pytest.approx(1e-3)
    assert lr_at(0.55, c) == pytest.approx(5e-4)
    assert lr_at(1.0, c) == pytest.approx(0.0)


def test_init_from_a_checkpoint_fine_tunes_it(tmp_path):
    data = write_tiny_data(tmp_path / "data")
    first = train(data, tmp_path / "a", _config(tmp_path, steps=2), progress=False)
    assert first["init"] is None
    weights = str(tmp_path / "a" / "model.pt")
    model = build_model(tmp_path / "a" / "model.json", "model", weights)
    saved = torch.load(weights)
    assert all(torch.equal(v, saved[k]) for k, v in model.state_dict().items())
    card = train(data, tmp_path / "b", _config(tmp_path, steps=1, init=weights), progress=False)
    assert card["init"] == weights and card["steps"] == 1


def test_permute_channels_reorders_the_chosen_images_only():
    from clipnav.tools.grounding.train import permute_channels

    x = torch.rand(6, 3, 4, 4)
    rows = np.array([True, False, True, True, False, True])
    out = permute_channels(x, rows, np.random.default_rng(0))
    for b in range(6):
        if not rows[b]:
            assert torch.equal(out[b], x[b])
            continue
        matches = [c2 for c in range(3) for c2 in range(3) if torch.equal(out[b, c], x[b, c2])]
        assert sorted(matches) == [0, 1, 2]  # every channel is one of the originals
        assert not torch.equal(out[b], x[b])  # never the identity order


def test_only_captions_without_a_colour_word_may_be_recoloured():
    from clipnav.tools.grounding.train import names_colour

    assert names_colour("the green plant") and names_colour("a bedroom with a blue bed")
    assert not names_colour("the bathroom") and not names_colour("water the plant")
    with pytest.raises(ConfigError, match=r"recolour must be a probability in \[0, 1\], got 2"):
        TrainConfig(recolour=2)


def test_repaint_rescales_walls_and_ceilings_and_keeps_their_pattern():
    from clipnav.tools.grounding.train import repaint

    from tests.grounding_fixtures import tiny_surfaces

    x = torch.rand(4, 3, 32, 32) * 0.8 + 0.1
    surfaces = torch.from_numpy(tiny_surfaces(4))
    out = repaint(x, surfaces, 1.0, seed=0, step=3)
    assert torch.equal(out[:, :, 8:24, 16:], x[:, :, 8:24, 16:])  # "other" pixels stay
    assert torch.equal(out[:, :, 24:], x[:, :, 24:])  # and floors (REPAINTED)
    wall = (slice(None), slice(None), slice(8, 24), slice(0, 16))
    ratio = out[wall] / x[wall]  # one gain per image and channel: the pattern stays
    unclamped = (out[wall] > 0) & (out[wall] < 1)
    for b in range(4):
        for c in range(3):
            r = ratio[b, c][unclamped[b, c]]
            assert len(r) > 100 and float(r.max() - r.min()) < 1e-4
    assert not torch.equal(out[:, :, :8], x[:, :, :8])  # the ceiling was repainted too
    assert torch.equal(out, repaint(x, surfaces, 1.0, seed=0, step=3))  # deterministic
    assert torch.equal(repaint(x, surfaces, 0.0, seed=0, step=3), x)


def test_repaint_needs_data_with_surfaces(tmp_path):
    data = write_tiny_data(tmp_path / "data", surfaces=False)
    with pytest.raises(TrainError, match="--repaint needs data with surface masks"):
        train(data, tmp_path / "run", _config(tmp_path, steps=1, repaint=0.5), progress=False)
    assert not (tmp_path / "run").exists()  # refused before anything is written
    train(data, tmp_path / "run", _config(tmp_path, steps=1, repaint=0.0), progress=False)
    with pytest.raises(ConfigError, match=r"repaint must be a probability in \[0, 1\], got -1"):
        TrainConfig(repaint=-1)


def test_calibration_on_a_layout_the_run_trained_on_is_refused(tmp_path):
    from clipnav.tools.grounding.calibrate import calibrate_run
    from clipnav.tools.grounding.shards import DataError

    data = write_tiny_data(tmp_path / "data")
    train(data, tmp_path / "run", _config(tmp_path, steps=1), progress=False)
    with pytest.raises(DataError, match=r"calibration scenes \['t'\] have layouts run was trained"):
        calibrate_run(tmp_path / "run", data)
    assert not (tmp_path / "run" / "thresholds.json").exists()


def test_layout_name_drops_the_appearance_suffix():
    from clipnav.tools.grounding.calibrate import layout_name

    assert layout_name("apartment_A_1001_rand") == "apartment_A_1001"
    assert layout_name("apartment_A_1001_var") == "apartment_A_1001"
    assert layout_name("apartment_A_1000") == "apartment_A_1000"
    assert layout_name("17DRP5sb8fy") == "17DRP5sb8fy"


def _write_calibration_data(directory, n=16):
    from dataclasses import replace

    from clipnav.tools.grounding.shards import SceneEntry, label_counts, write_manifest, write_shard

    from tests.grounding_fixtures import THINGS, tiny_views

    images, records = tiny_views("c", n, 5)
    # the first half of the poses stand in the bedroom: room cases of both kinds
    records = [replace(r, camera_room="room_1") if i < n // 2 else r for i, r in enumerate(records)]
    write_shard(directory / "shards/c.npz", images, records)
    entry = SceneEntry("c", "calibration", "shards/c.npz", n, "A", THINGS)
    write_manifest(directory, 32, {"tiny": True}, [entry], label_counts([(entry, records)]))
    return directory


def test_calibration_records_the_inference_precision_it_scored_at(tmp_path):
    from clipnav.navigator.scorers.learned import load_run
    from clipnav.tools.grounding.calibrate import calibrate_run

    data = write_tiny_data(tmp_path / "data")
    calib = _write_calibration_data(tmp_path / "calib")
    train(data, tmp_path / "run", _config(tmp_path, steps=1), progress=False)
    result = calibrate_run(tmp_path / "run", calib, precision="fp32")
    stored = json.loads((tmp_path / "run" / "thresholds.json").read_text())
    assert (stored["precision"], stored["precision_reason"]) == ("fp32", "asked for")
    assert result["precision"] == "fp32"
    # the record is no threshold: the run still loads, with the thresholds only
    assert "precision" not in load_run(tmp_path / "run").thresholds


def test_calibrating_again_says_it_dropped_the_stop_threshold(tmp_path, capsys):
    from clipnav.tools.cli.main import main

    data = write_tiny_data(tmp_path / "data")
    calib = _write_calibration_data(tmp_path / "calib")
    run = tmp_path / "run"
    train(data, run, _config(tmp_path, steps=1), progress=False)
    argv = ["grounding-calibrate", "--model", str(run), "--data", str(calib)]
    assert main([*argv, "--precision", "fp32"]) == 0
    assert "dropped" not in capsys.readouterr().out  # none stored yet
    stored = json.loads((run / "thresholds.json").read_text())
    (run / "thresholds.json").write_text(json.dumps({**stored, "stop_threshold": 0.42}))
    assert main([*argv, "--precision", "fp32"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        "dropped the stop_threshold 0.42 stored before (chosen with the earlier thresholds): "
        "run the never-stop calibration and `clipnav stop-calibrate` again (docs/NAVIGATION.md)"
    )
    assert "stop_threshold" not in json.loads((run / "thresholds.json").read_text())


def test_eval_and_calibrate_take_an_inference_precision_flag():
    from clipnav.tools.cli.commands import build_parser

    p = build_parser()
    a = p.parse_args(["grounding-calibrate", "--model", "r", "--data", "d"])
    assert a.precision == "auto"
    a = p.parse_args(
        ["grounding-eval", "--model", "r", "--data", "d", "--out", "o", "--precision", "fp32"]
    )
    assert a.precision == "fp32"
    with pytest.raises(SystemExit):
        p.parse_args(["grounding-calibrate", "--model", "r", "--data", "d", "--precision", "fp16"])
