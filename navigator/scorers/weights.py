"""What ``--clip-pretrained`` names: the one rule that tells a pretrained tag from a path.

It imports neither torch nor open_clip, so that callers can decide before either loads.
:class:`~.clip_config.ClipConfig`, the navigator factory, the evaluation preflight and
:mod:`~.clip_weights` (which looks a tag's weights up in the cache) all ask
:func:`weights_kind`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

WeightsKind = Literal["random", "tag", "file", "run"]
CHECKPOINT_SUFFIXES = (".pt", ".pth", ".bin", ".safetensors", ".npz", ".ckpt")
"""File name endings (any case) that mark a checkpoint file, whether or not it exists."""


def weights_kind(pretrained: str | Path | None) -> WeightsKind:
    """What ``pretrained`` names, the first that applies:

    - ``"random"``: None, random weights (benchmarks only);
    - ``"run"``: an existing directory, a grounder run (``clipnav grounding-train``);
    - ``"file"``: an existing file, or a value that looks like a path, existing or not: it
      holds a path separator, starts with ``~`` or ends with a checkpoint suffix
      (:data:`CHECKPOINT_SUFFIXES`), so that a missing file is reported as a missing file;
    - ``"tag"``: anything else, an open_clip pretrained tag (tags hold no slashes).
    """
    if pretrained is None:
        return "random"
    text = str(pretrained)
    path = Path(text).expanduser()
    if path.is_dir():
        return "run"
    looks_like_path = (
        "/" in text
        or os.sep in text
        or text.startswith("~")
        or text.lower().endswith(CHECKPOINT_SUFFIXES)
    )
    return "file" if path.is_file() or looks_like_path else "tag"


def is_local_weights(pretrained: str | Path | None) -> bool:
    """Whether ``pretrained`` names local weights (a file or a run directory), so that
    nothing is to be fetched from the model hub."""
    return weights_kind(pretrained) in ("file", "run")
