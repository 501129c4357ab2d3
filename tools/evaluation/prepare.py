"""The one way to set up episodes on a scene: :func:`prepare_episode`.

`clipnav run`, `clipnav demo`, the evaluation workers and the figure scripts all open a
scene through it, so that one episode is assembled one way: the navigator's model loaded
first, the cameras rendering what the navigator needs (segmentation, depth), the
navigator built for the scene, and the success checker on the same compiled scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from clipnav.navigator.base import Navigator
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.runner import EpisodeResult, StepObserver, run_episode
from clipnav.tools.evaluation.success import SuccessChecker


@dataclass(frozen=True)
class PreparedEpisode:
    """A scene opened for episodes: its environment, the navigator built for it and the
    success checker. It holds a renderer: :meth:`close` it, or use it in ``with``."""

    scene: Scene
    env: NavEnv
    navigator: Navigator
    checker: SuccessChecker

    def run(
        self, episode: Episode, *, seed: int, observer: StepObserver | None = None
    ) -> EpisodeResult:
        """Run ``episode`` (one of this scene's) with the navigator, from its start."""
        return run_episode(
            self.env, self.navigator, episode, self.checker, seed=seed, observer=observer
        )

    def close(self) -> None:
        self.env.close()

    def __enter__(self) -> PreparedEpisode:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def robot_for(spec: NavigatorSpec) -> RobotConfig:
    """The robot whose cameras render what ``spec``'s navigator reads (depth,
    segmentation: :attr:`NavigatorSpec.requirements`, its policy class's answer)."""
    needs = spec.requirements
    return RobotConfig(segmentation=needs.segmentation, depth=needs.depth)


def prepare_episode(
    navigator: NavigatorSpec | NavigatorFactory, scene_dir: Path
) -> PreparedEpisode:
    """The scene of ``scene_dir`` opened for the navigator ``navigator`` describes (a
    factory shares its loaded model across scenes).

    A CLIP model is loaded first: importing open_clip (torchvision -> triton) after a Mesa
    GL context exists crashes the process (SIGSEGV, seen with EGL and OSMesa alike). If
    the navigator cannot be built, the environment is closed before the error propagates.
    """
    factory = navigator if isinstance(navigator, NavigatorFactory) else NavigatorFactory(navigator)
    if factory.spec.uses_clip:
        factory.clip_scorer()
    robot = robot_for(factory.spec)
    env = NavEnv(load_scene(Path(scene_dir), robot), EnvConfig(robot=robot))
    try:
        nav = factory.for_scene(env.scene)
        checker = SuccessChecker(env.scene, env.data)
    except BaseException:
        env.close()
        raise
    return PreparedEpisode(env.scene, env, nav, checker)
