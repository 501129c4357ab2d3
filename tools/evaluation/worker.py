"""What every backend runs: :class:`EpisodeWorker` turns :class:`EpisodeTask` s into
results records, keeping scenes and the model open across episodes."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from clipnav.navigator.base import Navigator
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.tools.evaluation.runner import ObserverFor, run_episode
from clipnav.tools.evaluation.success import SuccessChecker
from clipnav.tools.evaluation.tasks import EpisodeTask, Record


def robot_for(spec: NavigatorSpec) -> RobotConfig:
    """The robot whose cameras render what the spec's navigator needs (depth,
    segmentation: :attr:`NavigatorSpec.requirements`)."""
    needs = spec.requirements
    return RobotConfig(segmentation=needs.segmentation, depth=needs.depth)


def open_env(scene_dir: Path, factory: NavigatorFactory) -> tuple[Scene, NavEnv, SuccessChecker]:
    """The scene's environment and success checker, for ``factory``'s navigator.

    A CLIP model is loaded first: importing open_clip (torchvision -> triton) after a Mesa
    GL context exists crashes the process (SIGSEGV, seen with EGL and OSMesa alike)."""
    if factory.spec.uses_clip:
        factory.clip_scorer()
    robot = robot_for(factory.spec)
    env = NavEnv(load_scene(scene_dir, robot), EnvConfig(robot=robot))
    checker = SuccessChecker(env.scene, env.data)
    return env.scene, env, checker


@dataclass
class _OpenScene:
    scene: Scene
    env: NavEnv
    checker: SuccessChecker
    navigator: Navigator


class EpisodeWorker:
    """Runs :class:`EpisodeTask` s and returns their records; what every backend runs.

    Keeps the environment and navigator of the last ``max_open_scenes`` scenes open, and
    the factory's model loaded, across episodes. An episode that raises becomes a failed
    record; failing to open a scene or build its navigator raises (the run cannot go on).
    """

    def __init__(
        self,
        factory: NavigatorFactory,
        observer_for: ObserverFor | None = None,
        *,
        max_open_scenes: int = 2,
    ) -> None:
        self.factory = factory
        self.observer_for = observer_for
        self.max_open_scenes = max_open_scenes
        self._open: OrderedDict[Path, _OpenScene] = OrderedDict()

    def _scene(self, scene_dir: Path) -> _OpenScene:
        """The open scene of ``scene_dir``, opened (and the oldest closed) if needed."""
        key = Path(scene_dir)
        if key in self._open:
            self._open.move_to_end(key)
            return self._open[key]
        while len(self._open) >= self.max_open_scenes:
            _, old = self._open.popitem(last=False)
            old.env.close()
        scene, env, checker = open_env(key, self.factory)
        try:
            navigator = self.factory.for_scene(scene)
        except BaseException:
            env.close()
            raise
        self._open[key] = _OpenScene(scene, env, checker, navigator)
        return self._open[key]

    def run(self, task: EpisodeTask) -> Record:
        """The results record of ``task``."""
        s = self._scene(task.scene_dir)
        e = task.episode
        try:
            obs = self.observer_for(e) if self.observer_for else None
            result = run_episode(s.env, s.navigator, e, s.checker, seed=task.seed, observer=obs)
            return result.record()
        except Exception as exc:  # noqa: BLE001 - recorded, and the run goes on
            return task.failed(self.factory.spec.navigator, exc)

    def close(self) -> None:
        while self._open:
            _, s = self._open.popitem(last=False)
            s.env.close()
