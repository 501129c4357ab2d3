"""`clipnav demo`: build the default apartment if missing, run one episode with the
navigator of ``--navigator`` (Seq CLIP-Nav by default).

It uses CLIP when CLIP's weights load; otherwise it says so in one line and runs the
grounder trained here (`clipnav grounding-train`) when one is at ``DEFAULT_GROUNDER``
(``--grounder``), labelled ``learned:<run>``, or else the semantic scorer, labelled as the
oracle it is, naming the commands that train a grounder. (`run` and `eval` with
`--scorer clip` never fall back.)
"""

from __future__ import annotations

import logging
from collections.abc import Collection
from dataclasses import replace
from pathlib import Path

from clipnav.navigator.instructions.breakdown import Breakdown
from clipnav.navigator.scorers.clip_weights import GROUNDER_RECIPE, GROUNDER_RUN
from clipnav.navigator.scorers.learned import CHECKPOINT, is_run_dir, load_run
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim.env import NavEnv
from clipnav.tools.cli.console import navigator_line, print_result
from clipnav.tools.episodes.benchmark_set import build_scene
from clipnav.tools.episodes.episode import load_episodes, select_episodes
from clipnav.tools.evaluation.prepare import prepare_episode
from clipnav.tools.evaluation.runner import EpisodeResult
from clipnav.tools.evaluation.tasks import episode_seed
from clipnav.tools.viz.figures import compose, topdown_map, views_strip
from clipnav.tools.viz.recording import RerunObserver

DEFAULT_SCENE = Path("scenes/apartment_A_0000")
DEFAULT_GROUNDER = GROUNDER_RUN
"""Where `clipnav demo` looks for a trained grounder (the README's training commands)."""
TRAIN_HINT = f"Train a grounder with `{GROUNDER_RECIPE}`."


def run_demo(
    scene_dir: Path,
    out: Path,
    spec: NavigatorSpec,
    episode_id: str | None,
    seed: int,
    explicit: Collection[str] = (),
    grounder: Path = DEFAULT_GROUNDER,
) -> int:
    """Run one episode of ``scene_dir`` (built first if missing) with the navigator of
    ``spec``; write its Rerun recording and a PNG (views and top-down map) into ``out``.

    explicit: threshold fields the user set (a grounder's stored ones do not replace
    them); grounder: the run used when CLIP's weights do not load, if it exists."""
    if not (scene_dir / "episodes.json").is_file():
        print(f"building the default apartment in {scene_dir} ...")
        build_scene(0, "A", scene_dir, episodes=10)
    episodes = load_episodes(scene_dir / "episodes.json")
    [episode] = select_episodes(episodes, episode_id) if episode_id else episodes[:1]
    factory = loadable(spec, grounder, explicit)
    out.mkdir(parents=True, exist_ok=True)
    rrd, png = out / f"{episode.id}.rrd", out / f"{episode.id}.png"
    with prepare_episode(factory, scene_dir) as prepared:
        print(navigator_line(prepared.navigator))
        observer = RerunObserver(rrd, prepared.scene)
        seed = episode_seed(seed, episode.scene, episode.id)
        result = prepared.run(episode, seed=seed, observer=observer)
        draw_episode(prepared.env, result, png)
    bd = getattr(prepared.navigator, "breakdown", None)  # the random walk reads none
    print_result(result, bd if isinstance(bd, Breakdown) else None)
    print(f"wrote {rrd} (open it with `clipnav replay {rrd}`) and {png}")
    return 0


def draw_episode(env: NavEnv, result: EpisodeResult, png: Path) -> None:
    """The views at the stop pose above the map of the trajectory, written as PNG."""
    episode = result.episode
    obs = env.teleport(env.pose)
    trajectory_map = topdown_map(
        env.navmap,
        env.scene.meta,
        pose=env.pose,
        pose_label="stop",
        trajectory=result.trajectory,
        start=episode.start,
        goal=episode.goal.point,
        title=f"{episode.id}: {episode.instruction}",
    )
    compose(views_strip(obs.views.rgb), trajectory_map).save(png)


def loadable(
    spec: NavigatorSpec, grounder: Path, explicit: Collection[str] = ()
) -> NavigatorFactory:
    """The factory of ``spec``, or of its :func:`fallback` (saying so in one line) when
    the spec's CLIP weights do not load."""
    factory = NavigatorFactory(spec)
    if not spec.uses_clip:
        return factory
    from clipnav.navigator.scorers.clip_weights import ClipWeightsError

    quiet = logging.getLogger("open_clip")  # the message below says it in one line
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        factory.clip_scorer()
    except ClipWeightsError:
        spec, line = fallback(spec, grounder, explicit)
        print(line)
        factory = NavigatorFactory(spec)
    finally:
        quiet.setLevel(level)
    return factory


def fallback(
    spec: NavigatorSpec, grounder: Path, explicit: Collection[str] = ()
) -> tuple[NavigatorSpec, str]:
    """The spec to run when CLIP's weights do not load, and the one line that says so:
    the grounder run at ``grounder`` when it exists, else the semantic oracle."""
    missing = (
        f"CLIP weights {spec.clip_model}/{spec.clip_pretrained} could not be loaded "
        "(no network, not in the cache)"
    )
    if is_run_dir(grounder) and (grounder / CHECKPOINT).is_file():
        trained_on = Path(str(load_run(grounder).card.get("data", "?"))).name
        line = (
            f"{missing}: running the LEARNED grounder {grounder} instead (a small open_clip "
            f"model trained here on rendered views, data {trained_on!r}; not CLIP)."
        )
        return spec.with_learned_run(grounder, explicit), line
    line = (
        f"{missing}: running the SEMANTIC ORACLE scorer instead, an upper bound on "
        f"grounding, not CLIP. Give weights with --clip-pretrained PATH. {TRAIN_HINT}"
    )
    return replace(spec, scorer="semantic"), line
