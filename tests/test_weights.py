"""The one rule for what --clip-pretrained names: a tag, a file or a run directory."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from clipnav.navigator.scorers.weights import is_local_weights, weights_kind


@pytest.mark.parametrize(
    ("value", "kind"),
    [
        (None, "random"),
        ("laion2b_s34b_b79k", "tag"),
        ("openai", "tag"),
        ("weights.pt", "file"),  # a checkpoint suffix, existing or not
        ("WEIGHTS.SAFETENSORS", "file"),
        ("model.ckpt", "file"),
        ("out/grounder", "file"),  # a path that does not exist: a missing file
        ("~/weights", "file"),
    ],
)
def test_names_without_files(value: str | None, kind: str) -> None:
    assert weights_kind(value) == kind
    assert is_local_weights(value) is (kind in ("file", "run"))


def test_existing_files_and_directories(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "grounder").mkdir()
    (tmp_path / "weights").write_bytes(b"")  # no suffix, no slash: a file because it exists
    assert weights_kind("grounder") == "run"  # a run directory named without a slash
    assert weights_kind(tmp_path / "grounder") == "run"
    assert weights_kind("weights") == "file"
    assert weights_kind(f"grounder{os.sep}") == "run"
    assert is_local_weights("grounder") and is_local_weights("weights")


def test_every_caller_asks_the_same_rule(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from clipnav.navigator.scorers.clip_config import ClipConfig
    from clipnav.navigator.scorers.learned import is_run_dir

    monkeypatch.chdir(tmp_path)
    (tmp_path / "grounder").mkdir()
    for value in ("laion2b_s34b_b79k", "weights.pt", "out/x", "grounder"):
        assert ClipConfig(pretrained=value).pretrained_is_path is is_local_weights(value)
        assert is_run_dir(value) is (weights_kind(value) == "run")
    assert ClipConfig(pretrained=None).pretrained_is_path is False
