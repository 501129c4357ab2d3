"""Where CLIP weights are looked for, and whether open_clip can have them without waiting.

open_clip fetches a pretrained tag's weights (and an ``hf-hub:`` model's config and
weights) from the Hugging Face hub, or for a few tags from a URL, into a cache; with no
network the hub client retries for about a minute before it gives up. Before open_clip is
asked, :func:`weights_access` looks in that cache itself
(``huggingface_hub.try_to_load_from_cache``; for a URL, the file open_clip downloads it
to):

- cached: open_clip loads them with the hub in offline mode (no network call at all);
- not cached, and the hub accepts one TCP connection within :data:`CONNECT_TIMEOUT_S`
  (through the HTTPS proxy when one is set; ``HF_HUB_OFFLINE`` set means it does not):
  open_clip downloads them as it always does;
- otherwise :class:`ClipWeightsError` at once, in one line: what was looked for, in which
  folders, and the three ways on (:data:`WAYS_ON`).

None of this imports torch or open_clip for an ``hf-hub:`` name or a tag of
:data:`HUB_TAGS` (:func:`quick_lookup`), so the command line can decide before either
loads (:mod:`tools.cli.weights_gate`); other tags ask open_clip's table.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import urllib.parse
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from clipnav.navigator.scorers.base import ScorerError
from clipnav.navigator.scorers.weights import weights_kind

DEFAULT_MODEL = "ViT-B-32"
"""The CLIP architecture the navigators load by default."""
DEFAULT_PRETRAINED = "laion2b_s34b_b79k"
"""Its default pretrained tag (LAION-2B, open_clip's best ViT-B-32)."""
HUB_TAGS: dict[tuple[str, str], str] = {
    ("ViT-B-32", "laion2b_s34b_b79k"): "laion/CLIP-ViT-B-32-laion2B-s34B-b79K/",
    ("ViT-B-32", "openai"): "timm/vit_base_patch32_clip_224.openai/",
    ("ViT-B-32", "datacomp_xl_s13b_b90k"): "laion/CLIP-ViT-B-32-DataComp.XL-s13B-b90K/",
    ("ViT-B-16", "openai"): "timm/vit_base_patch16_clip_224.openai/",
    ("ViT-B-16", "laion2b_s34b_b88k"): "laion/CLIP-ViT-B-16-laion2B-s34B-b88K/",
    ("ViT-L-14", "openai"): "timm/vit_large_patch14_clip_224.openai/",
}
"""(architecture, tag) -> the ``hf_hub`` of open_clip's pretrained config (copied from
``open_clip.get_pretrained_cfg``; a test checks they agree): the lookups that need no
open_clip, hence no torch."""
CONNECT_TIMEOUT_S = 2.0
"""The one connection attempt that decides whether the hub is reachable, seconds."""
HUB_WEIGHTS = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")
"""A hub repo's default weights files, in open_clip's order (safetensors first)."""
HUB_CONFIG = "open_clip_config.json"
URL_CACHE = Path("~/.cache/clip")
"""Where open_clip downloads URL weights without a cache_dir."""
GROUNDER_RUN = Path("out/grounder")
"""Where the README's commands put the grounder they train (`clipnav demo` looks there)."""
GROUNDER_RECIPE = (
    "clipnav grounding-data --apartments A:1000-1055 --out out/grounding-data && "
    f"clipnav grounding-train --data out/grounding-data --out {GROUNDER_RUN}"
)
"""The README's commands that train a grounder here (into :data:`GROUNDER_RUN`)."""
WAYS_ON = (
    "Ways on: --scorer semantic (the segmentation oracle: an upper bound, not CLIP); "
    "--clip-pretrained PATH (an open_clip checkpoint file, or a grounder run directory); "
    f"or train a grounder here, `{GROUNDER_RECIPE}`, and pass --clip-pretrained {GROUNDER_RUN}. "
    "With network the weights download into that cache once (HF_HOME moves it)"
)


class ClipWeightsError(ScorerError):
    """CLIP weights could not be found, downloaded or loaded."""


@dataclass(frozen=True)
class WeightsLookup:
    """What open_clip would fetch for one model name and tag.

    label: "MODEL/TAG" or the ``hf-hub:`` name. repo: the hub repo; needed: groups of
    alternative file names in it, one of each group must be cached. url, url_file: a
    URL download and the file it lands in. folders: the cache folders looked in.
    """

    label: str
    folders: tuple[Path, ...]
    repo: str | None = None
    needed: tuple[tuple[str, ...], ...] = ()
    url: str | None = None
    url_file: Path | None = None

    @property
    def wanted(self) -> str:
        """The files looked for, for a message."""
        if self.repo is None:
            return str(self.url_file)
        files = " and ".join(" or ".join(g) for g in self.needed)
        return f"hub repo {self.repo} ({files})"


def _hub_cache(cache_dir: str | None) -> Path:
    import huggingface_hub.constants

    return Path(cache_dir or huggingface_hub.constants.HF_HUB_CACHE).expanduser()


def _hub_files(spec: str) -> tuple[str, tuple[str, ...]]:
    """``org/repo/file`` (a pretrained config's ``hf_hub``) -> (repo, alternatives):
    open_clip tries a ``.safetensors`` twin of a ``.bin`` / ``.pth`` file first."""
    repo, filename = os.path.split(spec)
    if not filename:
        return repo, HUB_WEIGHTS
    stem, ext = os.path.splitext(filename)
    return repo, ((stem + ".safetensors", filename) if ext in (".bin", ".pth") else (filename,))


def _clean_tag(tag: str) -> str:
    """A tag as open_clip's table spells it (``open_clip.pretrained._clean_tag``)."""
    return tag.lower().replace("-", "_")


def quick_lookup(
    model_name: str, pretrained: str | None, cache_dir: str | None
) -> WeightsLookup | None:
    """:func:`lookup` for what needs no open_clip: an ``hf-hub:`` name, or a tag of
    :data:`HUB_TAGS`; None for anything else (nothing to fetch, or open_clip must say)."""
    if model_name.startswith("hf-hub:"):
        repo = model_name.removeprefix("hf-hub:")
        needed = ((HUB_CONFIG,), HUB_WEIGHTS)
        return WeightsLookup(model_name, (_hub_cache(cache_dir),), repo, needed)
    if pretrained is None or weights_kind(pretrained) != "tag":
        return None
    hub = HUB_TAGS.get((model_name.replace("/", "-"), _clean_tag(pretrained)))
    if hub is None:
        return None
    repo, names = _hub_files(hub)
    return WeightsLookup(f"{model_name}/{pretrained}", (_hub_cache(cache_dir),), repo, (names,))


def lookup(model_name: str, pretrained: str | None, cache_dir: str | None) -> WeightsLookup | None:
    """What open_clip fetches for ``model_name`` with ``pretrained`` (a tag); None when it
    fetches nothing (random weights, a local file, a ``local-dir:`` model, an unknown tag).
    Imports open_clip only for a tag :func:`quick_lookup` does not know."""
    quick = quick_lookup(model_name, pretrained, cache_dir)
    if quick is not None or model_name.startswith("hf-hub:"):
        return quick
    if weights_kind(pretrained) != "tag" or model_name.startswith("local-dir:"):
        return None  # random weights, a checkpoint file or a run directory
    import open_clip

    cfg = open_clip.get_pretrained_cfg(model_name.replace("/", "-"), pretrained)
    if not cfg or "file" in cfg:
        return None
    label = f"{model_name}/{pretrained}"
    if cfg.get("hf_hub"):
        repo, names = _hub_files(str(cfg["hf_hub"]))
        return WeightsLookup(label, (_hub_cache(cache_dir),), repo, (names,))
    if cfg.get("url"):
        folder = Path(cache_dir).expanduser() if cache_dir else URL_CACHE.expanduser()
        url = str(cfg["url"])
        return WeightsLookup(label, (folder,), url=url, url_file=folder / os.path.basename(url))
    return None


def find_cached(look: WeightsLookup) -> list[Path] | None:
    """The cached files ``look`` needs (one per group), or None if any is missing."""
    if look.repo is None:
        return [look.url_file] if look.url_file is not None and look.url_file.is_file() else None
    from huggingface_hub import try_to_load_from_cache

    found = []
    for group in look.needed:
        hit = None
        for name in group:
            path = try_to_load_from_cache(look.repo, name, cache_dir=look.folders[0])
            if isinstance(path, str):  # not None, nor the cached "does not exist" marker
                hit = Path(path)
                break
        if hit is None:
            return None
        found.append(hit)
    return found


def _target(url: str) -> tuple[str, int]:
    """The host and port a connection to ``url`` opens: its HTTPS / HTTP proxy's, if set."""
    parts = urllib.parse.urlsplit(url)
    host = parts.hostname or url
    port = parts.port or (80 if parts.scheme == "http" else 443)
    proxy = urllib.request.getproxies().get(parts.scheme or "https")
    if proxy and not urllib.request.proxy_bypass(host):
        p = urllib.parse.urlsplit(proxy if "//" in proxy else f"http://{proxy}")
        return p.hostname or host, p.port or 80
    return host, port


def unreachable(url: str, timeout: float = CONNECT_TIMEOUT_S) -> str | None:
    """Why ``url``'s host cannot be reached (None: it can): ``HF_HUB_OFFLINE`` is set, or
    one TCP connection did not open within ``timeout`` seconds (name lookup included)."""
    import huggingface_hub.constants

    if huggingface_hub.constants.HF_HUB_OFFLINE:
        return "HF_HUB_OFFLINE is set"
    host, port = _target(url)
    outcome: list[OSError | None] = []

    def attempt() -> None:
        try:
            socket.create_connection((host, port), timeout=timeout).close()
            outcome.append(None)
        except OSError as exc:
            outcome.append(exc)

    worker = threading.Thread(target=attempt, daemon=True)  # bounds a hanging name lookup
    worker.start()
    worker.join(timeout)
    if not outcome:
        return f"no connection to {host}:{port} within {timeout:g} s"
    if outcome[0] is not None:
        reason = outcome[0].strerror or type(outcome[0]).__name__
        return f"no connection to {host}:{port}: {reason}"
    return None


@contextlib.contextmanager
def hub_offline() -> Iterator[None]:
    """The hub client in offline mode (cached files only, no network) for the block."""
    import huggingface_hub.constants

    before = huggingface_hub.constants.HF_HUB_OFFLINE
    huggingface_hub.constants.HF_HUB_OFFLINE = True
    try:
        yield
    finally:
        huggingface_hub.constants.HF_HUB_OFFLINE = before


def not_found_message(look: WeightsLookup, why: str) -> str:
    """The one line of a failed lookup: what, where, why no download, the ways on."""
    folders = ", ".join(str(f) for f in look.folders)
    return (
        f"CLIP weights {look.label} are not cached and cannot be downloaded ({why}): looked "
        f"for {look.wanted} in {folders}. {WAYS_ON}"
    )


def weights_access(
    model_name: str, pretrained: str | None, cache_dir: str | None = None
) -> contextlib.AbstractContextManager[None]:
    """The context to run open_clip's model and tokenizer creation in: the hub offline
    when the weights are cached, as usual when they must be (and can be) downloaded or
    nothing is fetched. Raises :class:`ClipWeightsError` (one line) when they are not
    cached and the hub cannot be reached; decided within :data:`CONNECT_TIMEOUT_S`."""
    look = lookup(model_name, pretrained, cache_dir)
    if look is None:
        return contextlib.nullcontext()
    return hub_offline() if check_access(look) else contextlib.nullcontext()


def check_access(look: WeightsLookup) -> bool:
    """True when ``look``'s files are cached, False when they are not but the hub (or URL)
    answers; :class:`ClipWeightsError` (one line) otherwise. Within :data:`CONNECT_TIMEOUT_S`."""
    if find_cached(look) is not None:
        return True
    import huggingface_hub.constants

    why = unreachable(look.url or huggingface_hub.constants.ENDPOINT)
    if why is not None:
        raise ClipWeightsError(not_found_message(look, why))
    return False
