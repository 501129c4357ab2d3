"""Every input of an evaluation checked whole before anything is written or run.

:func:`preflight` opens each scene (``scene.json``, ``scene.xml`` and every mesh and
texture it names must load and compile), checks that every episode starts and ends on the
navigable map, that the results directory can be one, that the CLIP weights load and
that the LLM endpoint answers (``--breakdown llm``). Errors are :class:`ClipNavError` s
that name the file, the item and the fix; :func:`tools.evaluation.evaluate.evaluate`
calls it before it creates the results directory.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from clipnav.navigator.instructions.llm import LLMConfig, chat
from clipnav.navigator.scorers.weights import is_local_weights, weights_kind
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim import gl
from clipnav.sim.env import EnvConfig, scene_navmap
from clipnav.sim.errors import ConfigError, SceneError
from clipnav.sim.navmap import NavMap
from clipnav.sim.output import check_writable
from clipnav.sim.scene import load_meta, load_scene
from clipnav.tools.episodes.episode import (
    Episode,
    EpisodeError,
    SceneJob,
    episode_by_id,
    load_episodes,
)
from clipnav.tools.evaluation.prepare import robot_for
from clipnav.tools.evaluation.tasks import ParallelConfig, Record, episode_failed, episode_seed

Unnavigable = Literal["refuse", "fail"]
UNNAVIGABLE: tuple[str, ...] = get_args(Unnavigable)
LLM_PROBE = "Reply with the single word OK."
MAX_LISTED = 8
"""Episodes named in one error message (the count says how many more)."""


class UnnavigableEpisodeError(EpisodeError):
    """Episodes whose start or goal is off the navigable map."""


def scene_directory(path: Path) -> Path:
    """``path`` if it is a directory, else a SceneError that says what it is."""
    path = Path(path)
    if path.is_dir():
        return path
    if path.exists():
        raise SceneError(
            f"scene {path} is a file, not a scene directory (a directory with scene.xml, "
            "scene.json and episodes.json, made by `clipnav apartment` or `clipnav import`)"
        )
    raise SceneError(
        f"scene directory {path} does not exist; build one with "
        "`clipnav apartment --seed 0 --out DIR` or `clipnav import MESH --out DIR`"
    )


def check_out_dir(out: Path, what: str = "--out") -> None:
    """A results directory may be new or an existing directory, never a file; it must be
    possible to make it there (:func:`sim.output.check_writable`). Writes nothing."""
    out = Path(out)
    check_writable(out, what)  # first: names too long for the file system, dangling links
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{what} {out} is a file; give a directory for the results")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{what} {out}: {parent} is a file, not a directory")
            break
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {out}: cannot write in it (permission denied or read-only)")


def check_output_file(path: Path) -> None:
    """An output file may be new or an existing file, never a directory."""
    if Path(path).is_dir():
        raise ConfigError(f"--out {path} is a directory; give a file name, e.g. {path}/views.png")


@dataclass(frozen=True)
class Offmap:
    """An episode whose start or goal point is not navigable, and why."""

    episode: Episode
    reason: str

    def record(self, navigator: str, seed: int) -> Record:
        """Its failed results record (for ``unnavigable="fail"``)."""
        e = self.episode
        error = UnnavigableEpisodeError(self.reason)
        return episode_failed(e, navigator, episode_seed(seed, e.scene, e.id), error)


def offmap_episodes(jobs: Sequence[SceneJob], spec: NavigatorSpec) -> list[Offmap]:
    """Compile every scene of ``jobs`` (SceneError names what does not load) and list the
    episodes whose start or goal point is off the scene's navigable map."""
    robot = robot_for(spec)  # as the workers load it
    out = []
    for job in jobs:
        scene = load_scene(scene_directory(job.scene_dir), robot)
        navmap = scene_navmap(scene, EnvConfig(robot=robot))
        for e in job.episodes:
            reason = offmap_reason(e, navmap, job.scene_dir)
            if reason is not None:
                out.append(Offmap(e, reason))
    return out


def offmap_reason(e: Episode, navmap: NavMap, scene_dir: Path) -> str | None:
    """Why ``e``'s start or goal point is off ``navmap``, or None when both are on it."""
    where = []
    if not navmap.is_free(e.start.xy):
        where.append(f"start ({e.start.x:.2f}, {e.start.y:.2f})")
    if not navmap.is_free(e.goal.point):
        gx, gy = e.goal.point
        where.append(f"goal.point ({gx:.2f}, {gy:.2f})")
    if not where:
        return None
    return (
        f"episode {e.id!r} of {scene_dir}: {' and '.join(where)} "
        "not on the navigable map (outside it, in a wall or too close to one)"
    )


def run_episode_of(scene_dir: Path, episode_id: str, episodes_file: Path | None = None) -> Episode:
    """`clipnav run`'s checks before anything is loaded: the scene directory exists, the
    episodes file (``episodes_file``, else SCENE/episodes.json) loads, it has
    ``episode_id`` (else the nearest known ids), and that episode is of this scene."""
    scene_dir = scene_directory(Path(scene_dir))
    meta = load_meta(scene_dir)
    path = Path(episodes_file) if episodes_file else scene_dir / "episodes.json"
    episode = episode_by_id(load_episodes(path), episode_id, str(path))
    if episode.scene != meta.name:
        raise EpisodeError(
            f"episode {episode.id!r} of {path} is of scene {episode.scene!r}, not of "
            f"{scene_dir} (scene {meta.name!r}); give --scene the directory of scene "
            f"{episode.scene!r} (for the same scan under another name, import the episodes "
            "again with --scene-name)"
        )
    return episode


def check_on_map(e: Episode, navmap: NavMap, scene_dir: Path) -> None:
    """UnnavigableEpisodeError when ``e`` starts or ends off ``navmap``."""
    reason = offmap_reason(e, navmap, scene_dir)
    if reason is not None:
        raise UnnavigableEpisodeError(
            f"{reason}; fix its start / goal.point in the episodes file or choose another episode"
        )


def check_llm(spec: NavigatorSpec) -> None:
    """For ``--breakdown llm``: the environment names a model and its endpoint answers."""
    if spec.navigator == "random" or spec.clipnav.breakdown != "llm":
        return
    chat(LLMConfig.from_env(), LLM_PROBE)  # LLMError says what is missing or unreachable


def preflight(
    jobs: Sequence[SceneJob],
    spec: NavigatorSpec,
    out: Path,
    *,
    seed: int = 0,
    parallel: ParallelConfig = ParallelConfig(),
    factory: NavigatorFactory | None = None,
    unnavigable: Unnavigable = "refuse",
) -> list[Record]:
    """Check every input of an evaluation; return the failed records of off-map episodes
    when ``unnavigable="fail"`` (with "refuse" they raise UnnavigableEpisodeError).

    In this process (the serial backend) ``factory``'s CLIP model is loaded here, so a bad
    checkpoint stops the run before anything is written; for worker backends a checkpoint
    file is read safely here (workers then load the model themselves).
    """
    if unnavigable not in UNNAVIGABLE:
        raise ConfigError(f"unnavigable must be one of {UNNAVIGABLE}, got {unnavigable!r}")
    check_out_dir(out)
    gl.check_backend()  # MUJOCO_GL names a backend that can render here
    check_llm(spec)
    if spec.uses_clip:
        if parallel.backend == "serial" and factory is not None:
            factory.clip_scorer()  # ClipWeightsError says how to provide weights
        elif is_local_weights(spec.clip_pretrained):
            from clipnav.navigator.scorers.clip import check_checkpoint_file  # open_clip: on demand
            from clipnav.navigator.scorers.learned import load_run

            path = str(spec.clip_pretrained)
            if weights_kind(path) == "run":  # a grounder run: its model.json and model.pt
                path = str(load_run(path).checkpoint)
            check_checkpoint_file(path)  # workers load the model itself
        else:  # a tag: cached, or the hub answers (ClipWeightsError at once otherwise)
            from clipnav.navigator.scorers.clip_weights import weights_access

            weights_access(spec.clip_model, spec.clip_pretrained)
    offmap = offmap_episodes(jobs, spec)
    if offmap and unnavigable == "refuse":
        shown = "; ".join(o.reason for o in offmap[:MAX_LISTED])
        more = f" (and {len(offmap) - MAX_LISTED} more)" if len(offmap) > MAX_LISTED else ""
        raise UnnavigableEpisodeError(
            f"{len(offmap)} episode(s) start or end off the navigable map: {shown}{more}. "
            "Fix their start / goal.point in the episodes file, leave them out with "
            "--episodes ID,ID,..., or pass --unnavigable fail to record them as errors"
        )
    return [o.record(spec.navigator, seed) for o in offmap]
