"""What every backend runs: :class:`EpisodeWorker` turns :class:`EpisodeTask` s into
results records, keeping scenes and the model open across episodes."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from clipnav.navigator.spec import NavigatorFactory
from clipnav.tools.evaluation.prepare import PreparedEpisode, prepare_episode
from clipnav.tools.evaluation.runner import ObserverFor
from clipnav.tools.evaluation.tasks import EpisodeTask, Record


class EpisodeWorker:
    """Runs :class:`EpisodeTask` s and returns their records; what every backend runs.

    Keeps the scenes of the last ``max_open_scenes`` scene directories open (environment
    and navigator, :func:`prepare_episode`), and the factory's model loaded, across
    episodes. An episode that raises becomes a failed record; failing to open a scene or
    build its navigator raises (the run cannot go on).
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
        self._open: OrderedDict[Path, PreparedEpisode] = OrderedDict()

    def _scene(self, scene_dir: Path) -> PreparedEpisode:
        """The open scene of ``scene_dir``, opened (and the oldest closed) if needed."""
        key = Path(scene_dir)
        if key in self._open:
            self._open.move_to_end(key)
            return self._open[key]
        while len(self._open) >= self.max_open_scenes:
            _, old = self._open.popitem(last=False)
            old.close()
        self._open[key] = prepare_episode(self.factory, key)
        return self._open[key]

    def run(self, task: EpisodeTask) -> Record:
        """The results record of ``task``."""
        s = self._scene(task.scene_dir)
        e = task.episode
        try:
            obs = self.observer_for(e) if self.observer_for else None
            return s.run(e, seed=task.seed, observer=obs).record()
        except Exception as exc:  # noqa: BLE001 - recorded, and the run goes on
            return task.failed(self.factory.spec.navigator, exc)

    def close(self) -> None:
        while self._open:
            _, s = self._open.popitem(last=False)
            s.close()
