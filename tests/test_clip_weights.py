"""Where CLIP weights are looked for (navigator/scorers/clip_weights.py): the cache is
read before open_clip is asked, cached weights load with no network call, missing ones
fail at once in one line, and the hub's reachability is decided by one bounded attempt."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import huggingface_hub.constants
import open_clip
import pytest
import torch
from clipnav.navigator.scorers import clip_weights
from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
from clipnav.navigator.scorers.clip_weights import (
    DEFAULT_MODEL,
    DEFAULT_PRETRAINED,
    GROUNDER_RECIPE,
    HUB_TAGS,
    ClipWeightsError,
    WeightsLookup,
    find_cached,
    lookup,
    quick_lookup,
    unreachable,
    weights_access,
)

from tests.offline import no_network
from tests.tiny_clip import TINY_CLIP_CONFIG

TINY = "clipnav-tiny-weights"
REPO = "clipnav-test/tiny-weights"


@pytest.fixture
def tiny_tags(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The tiny architecture with two pretrained tags: one on the hub, one at a URL."""
    monkeypatch.setitem(open_clip.factory._MODEL_CONFIGS, TINY, TINY_CLIP_CONFIG)
    tags = {
        "hub": {"url": "", "hf_hub": f"{REPO}/"},
        "url": {"url": "https://example.org/weights/tiny-1234.pt", "hf_hub": ""},
    }
    monkeypatch.setitem(open_clip.pretrained._PRETRAINED, TINY, tags)
    yield


def hub_cache_with(cache: Path, repo: str, files: dict[str, bytes | None]) -> Path:
    """A Hugging Face cache folder holding ``files`` of ``repo`` at one snapshot
    (bytes None: a tiny model's state dict)."""
    folder = cache / f"models--{repo.replace('/', '--')}"
    snap = folder / "snapshots" / "0123abcd"
    snap.mkdir(parents=True)
    (folder / "refs").mkdir()
    (folder / "refs" / "main").write_text("0123abcd")
    for name, data in files.items():
        if data is None:
            torch.manual_seed(0)
            torch.save(open_clip.create_model(TINY).state_dict(), snap / name)
        else:
            (snap / name).write_bytes(data)
    return cache


def test_a_tag_is_looked_up_where_open_clip_would_fetch_it(tiny_tags: None, tmp_path: Path) -> None:
    hub = lookup(TINY, "hub", str(tmp_path))
    assert hub == WeightsLookup(
        f"{TINY}/hub",
        (tmp_path,),
        REPO,
        (("open_clip_model.safetensors", "open_clip_pytorch_model.bin"),),
    )
    assert hub is not None and hub.wanted == (
        f"hub repo {REPO} (open_clip_model.safetensors or open_clip_pytorch_model.bin)"
    )
    url = lookup(TINY, "url", None)
    assert url is not None and url.url_file == Path("~/.cache/clip/tiny-1234.pt").expanduser()
    named = lookup("hf-hub:org/model", None, str(tmp_path))
    assert named is not None and named.needed[0] == ("open_clip_config.json",)
    for nothing in ((TINY, None), (TINY, "/some/file.pt"), (TINY, "no_such_tag")):
        assert lookup(*nothing, None) is None  # random weights, a file, or an unknown tag
    real = lookup("ViT-B-32", "laion2b_s34b_b79k", None)
    assert real is not None and real.repo == "laion/CLIP-ViT-B-32-laion2B-s34B-b79K"
    assert real.folders == (Path(huggingface_hub.constants.HF_HUB_CACHE),)


def test_find_cached_reads_the_hub_cache_layout(tiny_tags: None, tmp_path: Path) -> None:
    look = lookup(TINY, "hub", str(tmp_path))
    assert look is not None and find_cached(look) is None
    hub_cache_with(tmp_path, REPO, {"open_clip_pytorch_model.bin": b"x"})
    assert find_cached(look) == [
        tmp_path
        / f"models--{REPO.replace('/', '--')}"
        / "snapshots"
        / "0123abcd"
        / "open_clip_pytorch_model.bin"
    ]


def test_cached_weights_load_with_no_network_call(
    tiny_tags: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = hub_cache_with(tmp_path, REPO, {"open_clip_pytorch_model.bin": None})
    tried = no_network(monkeypatch)
    scorer = ClipScorer.load(ClipConfig(model_name=TINY, pretrained="hub", cache_dir=str(cache)))
    assert tried == [] and scorer.name == f"clip:{TINY}/hub"
    assert huggingface_hub.constants.HF_HUB_OFFLINE is False  # offline only while loading


def test_missing_weights_offline_fail_at_once_in_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    tried = no_network(monkeypatch)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path))
    start = time.perf_counter()
    with pytest.raises(ClipWeightsError) as info:
        ClipScorer.load(ClipConfig())  # the default: ViT-B-32 laion2b_s34b_b79k
    assert time.perf_counter() - start < 5 and tried == []
    assert str(info.value) == (
        "CLIP weights ViT-B-32/laion2b_s34b_b79k are not cached and cannot be downloaded "
        "(HF_HUB_OFFLINE is set): looked for hub repo laion/CLIP-ViT-B-32-laion2B-s34B-b79K "
        f"(open_clip_model.safetensors or open_clip_pytorch_model.bin) in {tmp_path}. Ways "
        "on: --scorer semantic (the segmentation oracle: an upper bound, not CLIP); "
        "--clip-pretrained PATH (an open_clip checkpoint file, or a grounder run directory); "
        "or train a grounder here, `clipnav grounding-data --apartments A:1000-1055 --out "
        "out/grounding-data && clipnav grounding-train --data out/grounding-data --out "
        "out/grounder`, and pass --clip-pretrained out/grounder. With network the weights "
        "download into that cache once (HF_HOME moves it)"
    )
    assert "ClipConfig" not in str(info.value)


def test_without_hf_hub_offline_one_connection_attempt_decides(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    tried = no_network(monkeypatch, refuse=OSError)  # "network unreachable"
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", False)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path))
    for name in ("HTTPS_PROXY", "https_proxy", "ALL_PROXY", "all_proxy"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(ClipWeightsError, match=r"\(no connection to huggingface\.co:443: "):
        ClipScorer.load(ClipConfig())
    assert tried == [("huggingface.co", 443)]


def test_the_recipe_is_the_grounder_commands_defaults() -> None:
    from clipnav.tools.cli.demo import DEFAULT_GROUNDER
    from clipnav.tools.grounding.config import DEFAULT_APARTMENTS

    assert f"--apartments {DEFAULT_APARTMENTS} " in GROUNDER_RECIPE
    assert GROUNDER_RECIPE.endswith(f"--out {DEFAULT_GROUNDER}")


def test_a_reachable_hub_downloads_as_open_clip_does(
    tiny_tags: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(clip_weights, "unreachable", lambda url: None)
    access = weights_access(TINY, "hub", str(tmp_path))  # not cached, hub answers
    with access:
        assert huggingface_hub.constants.HF_HUB_OFFLINE is False  # open_clip may download
    hub_cache_with(tmp_path, REPO, {"open_clip_model.safetensors": b"x"})
    with weights_access(TINY, "hub", str(tmp_path)):
        assert huggingface_hub.constants.HF_HUB_OFFLINE is True  # cached: no network
    assert isinstance(weights_access(TINY, None), contextlib.nullcontext)


def test_a_hanging_connection_is_given_up_on_time(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", False)

    class Hanging:
        def close(self) -> None: ...

    monkeypatch.setattr(socket, "create_connection", lambda *a, **k: time.sleep(3) or Hanging())
    for name in ("HTTPS_PROXY", "https_proxy"):
        monkeypatch.delenv(name, raising=False)
    start = time.perf_counter()
    why = unreachable("https://hub.example:8443", timeout=0.2)
    assert time.perf_counter() - start < 1.5
    assert why == "no connection to hub.example:8443 within 0.2 s"


def test_the_attempt_goes_through_the_https_proxy(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HTTPS_PROXY", "http://proxy.example:3128")
    monkeypatch.delenv("NO_PROXY", raising=False)
    monkeypatch.delenv("no_proxy", raising=False)
    assert clip_weights._target("https://huggingface.co") == ("proxy.example", 3128)
    monkeypatch.setenv("NO_PROXY", "huggingface.co")
    assert clip_weights._target("https://huggingface.co") == ("huggingface.co", 443)


@pytest.mark.parametrize(("model", "tag"), sorted(HUB_TAGS))
def test_the_table_of_hub_tags_is_open_clips(model: str, tag: str, tmp_path: Path) -> None:
    """The tags looked up without open_clip give what open_clip's own table gives."""
    assert HUB_TAGS[model, tag] == open_clip.get_pretrained_cfg(model, tag)["hf_hub"]
    assert quick_lookup(model, tag, str(tmp_path)) == lookup(model, tag, str(tmp_path))
    spelled = tag.upper().replace("_", "-")  # open_clip cleans a tag: lower case, "_"
    assert quick_lookup(model, spelled, None) is not None


def test_the_default_weights_are_in_the_table() -> None:
    assert (DEFAULT_MODEL, DEFAULT_PRETRAINED) in HUB_TAGS
    assert (ClipConfig().model_name, ClipConfig().pretrained) == (DEFAULT_MODEL, DEFAULT_PRETRAINED)


def test_quick_lookup_leaves_other_tags_to_open_clip(tmp_path: Path) -> None:
    assert quick_lookup("ViT-B-32", "laion400m_e32", None) is None  # open_clip knows it
    assert lookup("ViT-B-32", "laion400m_e32", None) is not None
    assert quick_lookup("ViT-B-32", None, None) is None
    assert quick_lookup("ViT-B-32", str(tmp_path / "w.pt"), None) is None
