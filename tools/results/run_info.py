"""Which navigator, scorer and grounder a results directory holds, read from its
``run.json`` config, so that tables never show oracle and CLIP results alike.

scorer is ``"clip"`` (an open_clip model by name and tag or checkpoint), ``"learned"`` (a
grounder run directory from `clipnav grounding-train`), ``"semantic-oracle"`` (reads the
segmentation: an upper bound on grounding, not CLIP) or ``"none"`` (the random walk).
grounder names the weights: ``"ViT-B-32/laion2b_s34b_b79k"``, the run directory, or None.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class RunInfo:
    """The navigator, scorer and grounder of one run (see the module docstring)."""

    navigator: str
    scorer: str
    grounder: str | None = None

    def label(self) -> str:
        """``"seq-clip-nav, semantic-oracle"``, ``"value-map, learned out/grounder"``."""
        scorer = self.scorer if self.grounder is None else f"{self.scorer} {self.grounder}"
        return f"{self.navigator}, {scorer}"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def run_info(config: Mapping[str, Any]) -> RunInfo:
    """The RunInfo of a run's config (run.json ``config``: ``navigator`` is the navigator
    spec's JSON with its ``name``, or, in old files, the name alone)."""
    nav = config.get("navigator")
    if not isinstance(nav, Mapping):
        return RunInfo(navigator=str(nav or "?"), scorer="?")
    name = str(nav.get("name") or nav.get("navigator") or "?")
    scorer = nav.get("scorer")
    if name == "random":
        return RunInfo(name, "none")
    if scorer is None:
        return RunInfo(name, "?")
    if scorer == "semantic":
        return RunInfo(name, "semantic-oracle")
    model, pretrained = str(nav.get("clip_model")), nav.get("clip_pretrained")
    if pretrained is not None and Path(model).parent == Path(pretrained):  # RUN/model.json
        return RunInfo(name, "learned", str(pretrained))
    return RunInfo(name, "clip", f"{model}/{pretrained}")
