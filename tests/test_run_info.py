"""Which navigator, scorer and grounder a run's config names (tools/results/run_info.py)."""

from __future__ import annotations

from clipnav.navigator.spec import NavigatorSpec
from clipnav.tools.evaluation.evaluate import run_config
from clipnav.tools.results.run_info import RunInfo, run_info
from clipnav.tools.results.summary import summarize


def test_each_scorer_is_named() -> None:
    def info(spec: NavigatorSpec) -> RunInfo:
        return run_info(run_config(spec, 0, []))

    assert info(NavigatorSpec(navigator="random")) == RunInfo("random", "none")
    oracle = info(NavigatorSpec(navigator="value-map", scorer="semantic"))
    assert oracle == RunInfo("value-map", "semantic-oracle")
    assert oracle.label() == "value-map, semantic-oracle"
    clip = info(NavigatorSpec(clip_precision="fp32"))
    assert clip == RunInfo("seq-clip-nav", "clip", "ViT-B-32/laion2b_s34b_b79k")
    assert clip.label() == "seq-clip-nav, clip ViT-B-32/laion2b_s34b_b79k"


def test_a_grounder_run_is_learned_and_named_by_its_directory() -> None:
    config = {
        "navigator": {
            "name": "clip-nav",
            "scorer": "clip",
            "clip_model": "out/grounder/model.json",  # as NavigatorSpec.with_learned_run sets
            "clip_pretrained": "out/grounder",
        }
    }
    assert run_info(config) == RunInfo("clip-nav", "learned", "out/grounder")
    assert run_info({"navigator": "clip-nav"}) == RunInfo("clip-nav", "?")  # an old run.json


def test_summary_json_carries_navigator_scorer_and_grounder() -> None:
    data = summarize([], run=RunInfo("clip-nav", "learned", "out/grounder")).to_dict()
    assert (data["navigator"], data["scorer"], data["grounder"]) == (
        "clip-nav",
        "learned",
        "out/grounder",
    )
    text = summarize([], run=RunInfo("random", "none")).format_table()
    assert text.splitlines()[0] == "navigator random, scorer none, grounder -"
