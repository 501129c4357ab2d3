"""Nothing in a file runs (group 1): files that would run code when unpickled (a crafted
training state, checkpoint or navmap cache) are refused with one line, and the code in
them never runs (the file it would write is never written)."""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from collections.abc import Callable
from pathlib import Path

import clipnav.navigator.scorers.clip  # noqa: F401 - open_clip before any GL context exists
import clipnav.tools.grounding.train  # noqa: F401 - the same
import numpy as np
import pytest
import torch

from tests.integrity import RANDOM, assert_refused, build_house, copy_house
from tests.tiny_clip import TINY_CLIP_CONFIG

Case = Callable[[Path, Path, Path], tuple[list[str], list[str]]]
"""(house copy, tmp dir, marker file) -> (command line, expected fragments)."""


class Exploit:
    """Unpickling it writes ``marker``: what a crafted file would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_pickle"))


def crafted_state(d: Path, tmp: Path, marker: Path) -> tuple[list[str], list[str]]:
    run = tmp / "run"
    run.mkdir()
    state = {"settings": {}, "model": {}, "optimizer": {}, "state": Exploit(marker)}
    torch.save(state, run / "state.pt")
    args = ["grounding-train", "--data", str(tmp / "data"), "--out", str(run), "--steps", "1"]
    return [*args, "--no-progress"], [
        f"{run / 'state.pt'} is not a training state written by clipnav grounding-train",
        "refused without running anything in it",
    ]


def crafted_plain_pickle_state(d: Path, tmp: Path, marker: Path) -> tuple[list[str], list[str]]:
    run = tmp / "run"
    run.mkdir()
    (run / "state.pt").write_bytes(pickle.dumps({"state": Exploit(marker)}))
    args = ["grounding-train", "--data", str(tmp / "data"), "--out", str(run), "--steps", "1"]
    return [*args, "--no-progress"], [f"{run / 'state.pt'} is not a training state"]


def crafted_checkpoint(d: Path, tmp: Path, marker: Path) -> tuple[list[str], list[str]]:
    cfg = tmp / "clipnav-tiny-pickle.json"
    cfg.write_text(json.dumps(TINY_CLIP_CONFIG))
    weights = tmp / "weights.pt"
    torch.save({"state_dict": Exploit(marker)}, weights)
    args = ["eval", "--scene", str(d), "--out", str(tmp / "results"), "--navigator", "clip-nav"]
    args += ["--scorer", "clip", "--clip-model", str(cfg), "--clip-pretrained", str(weights)]
    return [*args, "--no-progress"], [f"{weights} is not an open_clip checkpoint"]


def crafted_run_checkpoint(d: Path, tmp: Path, marker: Path) -> tuple[list[str], list[str]]:
    run = tmp / "run"
    run.mkdir()
    (run / "model.json").write_text(json.dumps(TINY_CLIP_CONFIG))
    torch.save({"state_dict": Exploit(marker)}, run / "model.pt")
    args = ["eval", "--scene", str(d), "--out", str(tmp / "results"), "--navigator", "clip-nav"]
    args += ["--scorer", "clip", "--clip-pretrained", str(run), "--no-progress"]
    return args, [f"{run / 'model.pt'} is not an open_clip checkpoint"]


def crafted_navmap(d: Path, tmp: Path, marker: Path) -> tuple[list[str], list[str]]:
    buffer = io.BytesIO()
    np.save(buffer, np.array([Exploit(marker)], dtype=object), allow_pickle=True)
    with zipfile.ZipFile(d / "navmap.npz", "w") as z:
        for key in ("format_version", "occupancy", "shape", "origin", "config", "fingerprint"):
            z.writestr(f"{key}.npy", buffer.getvalue())
    args = ["eval", "--scene", str(d), "--out", str(tmp / "results"), *RANDOM]
    return args, [f"{d / 'navmap.npz'} is not a navmap cache", "allow_pickle=False"]


CASES: dict[str, Case] = {
    "grounding-train resuming a crafted state.pt": crafted_state,
    "grounding-train resuming a plain pickle": crafted_plain_pickle_state,
    "eval with a crafted --clip-pretrained checkpoint": crafted_checkpoint,
    "eval with a grounder run whose model.pt is crafted": crafted_run_checkpoint,
    "eval over a crafted navmap cache": crafted_navmap,
}


@pytest.mark.parametrize("case", [pytest.param(c, id=n) for n, c in CASES.items()])
def test_a_file_that_would_run_code_is_refused_and_nothing_runs(
    case: Case, house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path / "in")
    marker = tmp_path / "ran.txt"
    args, expected = case(d, tmp_path, marker)
    assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[marker])
    with pytest.raises(RuntimeError, match="ran"):  # the crafted file does run code, unsafely
        pickle.loads(pickle.dumps(Exploit(marker)))
        raise RuntimeError(marker.read_text())
    marker.unlink()
