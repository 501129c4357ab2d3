"""Episodes for any scene directory with rooms and objects (apartments, imported MP3D
``.house`` scans, HM3D semantics): the true-by-construction REVERIE-style generator of
:mod:`tools.episodes.apartment`, and a report of which objects became targets and why
the others did not."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ClipNavError
from clipnav.sim.output import OutputError, check_new
from clipnav.sim.scene import SceneMeta, SceneObject, load_scene
from clipnav.sim.visibility import geom_ids_by_label, object_visible
from clipnav.tools.episodes.apartment import ApartmentEpisodeGenerator, EpisodeGenConfig
from clipnav.tools.episodes.episode import Episode, save_episodes

SKIP_REASONS: dict[str, str] = {
    "no_room": "not inside any room of scene.json",
    "no_activity": "no activity for its category (--generic-activities: 'find the ...')",
    "not_visible": "not seen from any navigable point within the success radius",
    "ambiguous": "not told apart from another of its category in its room",
    "room_unnamed": "its room is not told apart from the others of its type",
    "no_start": "no navigable start >= 2 m of path away outside its room",
    "not_tried": "not tried: the episode count was reached first",
}
"""Why an object got no episode (keys of ``EpisodeReport.skipped``)."""


class EpisodeMakeError(ClipNavError):
    """A scene cannot get episodes: it has no rooms or no objects."""


@dataclass(frozen=True)
class EpisodeReport:
    """scene: its name. objects: objects in scene.json. episodes: episodes made.
    qualified: ids of the objects that got an episode. skipped: (object id, reason key)
    for every other object, in scene.json order."""

    scene: str
    objects: int
    episodes: int
    qualified: tuple[str, ...]
    skipped: tuple[tuple[str, str], ...]

    def counts(self) -> dict[str, int]:
        """Reason key -> number of objects skipped for it (only reasons that occur)."""
        out: dict[str, int] = {}
        for _, reason in self.skipped:
            out[reason] = out.get(reason, 0) + 1
        return out

    def text(self) -> str:
        lines = [
            f"{self.scene}: {self.episodes} episodes; {len(self.qualified)} of {self.objects} "
            "objects qualified as targets"
        ]
        for reason, n in sorted(self.counts().items(), key=lambda kv: -kv[1]):
            lines.append(f"  skipped {n:4d}: {SKIP_REASONS[reason]}")
        return "\n".join(lines)


def report_of(
    meta: SceneMeta, gen: ApartmentEpisodeGenerator, episodes: list[Episode]
) -> EpisodeReport:
    """The report of one ``gen.generate()`` run on ``meta``."""
    skipped = []
    for o in meta.objects:
        if o.room_id is None:
            skipped.append((o.id, "no_room"))
        elif not gen.activities(o):
            skipped.append((o.id, "no_activity"))
        elif gen.outcomes.get(o.id, "not_tried") != "episode":
            skipped.append((o.id, gen.outcomes.get(o.id, "not_tried")))
    qualified = tuple(o.id for o in meta.objects if gen.outcomes.get(o.id) == "episode")
    return EpisodeReport(meta.name, len(meta.objects), len(episodes), qualified, tuple(skipped))


def generate_episodes(
    scene_dir: Path, config: EpisodeGenConfig
) -> tuple[list[Episode], EpisodeReport]:
    """REVERIE-style episodes for a scene directory, in memory (nothing is written but
    the scene's navmap cache). Raises :class:`EpisodeMakeError` for a scene without
    rooms or objects (a geometry-only import), or for which no episode could be made."""
    scene = load_scene(scene_dir)
    meta = scene.meta
    if not meta.rooms or not meta.objects:
        raise EpisodeMakeError(
            f"scene {meta.name!r} ({scene_dir}) has {len(meta.rooms)} rooms and "
            f"{len(meta.objects)} objects: episodes need both. Import the scan with its "
            "semantics (--house FILE.house, or HM3D's .semantic.glb + .semantic.txt)"
        )
    with NavEnv(scene, EnvConfig()) as env:
        env.reset(seed=config.seed)  # forwards the model: rays need world-frame geom poses
        geoms = geom_ids_by_label(env.scene.model)
        h = env.scene.robot.camera_height

        def visible(obj: SceneObject, xy: np.ndarray) -> bool:
            cam = (float(xy[0]), float(xy[1]), h)
            return object_visible(env.scene.model, env.data, obj, geoms.get(obj.id, []), cam)

        gen = ApartmentEpisodeGenerator(env.scene.meta, env.navmap, visible, config)
        episodes = gen.generate()
    report = report_of(meta, gen, episodes)
    if not episodes:
        reasons = "; ".join(f"{n} {SKIP_REASONS[k]}" for k, n in report.counts().items())
        raise EpisodeMakeError(
            f"scene {meta.name!r} ({scene_dir}): no episode could be made, nothing written "
            f"(objects skipped: {reasons or 'none'})"
        )
    return episodes, report


def make_episodes(
    scene_dir: Path, config: EpisodeGenConfig, out: Path | None = None, *, force: bool = False
) -> tuple[list[Episode], EpisodeReport]:
    """:func:`generate_episodes`, written to ``out`` (default ``scene_dir/episodes.json``).
    An existing ``out`` is replaced (whole: written beside it, then renamed) only with
    ``force``; the path is checked before anything is made."""
    path = Path(out) if out else Path(scene_dir) / "episodes.json"
    if path.is_dir():
        raise OutputError(f"--out {path} is a directory; give the episodes file, FILE.json")
    check_new(path, force=force)
    episodes, report = generate_episodes(scene_dir, config)
    save_episodes(path, report.scene, episodes)
    return episodes, report
