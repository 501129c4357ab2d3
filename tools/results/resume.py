"""Resume by content: a recorded episode is skipped only if it is still the same episode
in the same scene.

Each record stores the fingerprint of its episode (the canonical JSON of
``Episode.to_json``) and of its scene (``sim.scene.scene_fingerprint``). Before a run
resumes, :func:`changed_keys` compares them with the episodes about to run; a changed
episode, a changed scene, or a record without fingerprints (written by an older clipnav)
is refused by :func:`check_unchanged` unless the run reruns them (``--rerun-changed``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clipnav.tools.episodes.episode import SceneJob
from clipnav.tools.results.records import EpisodeKey, ResultsError

MAX_LISTED = 8
"""Episodes named in the refusal (the count says how many more)."""
WHY = {
    "episode": "its episode changed",
    "scene": "its scene's files changed",
    "unknown": "recorded without fingerprints by an older clipnav",
}


@dataclass(frozen=True)
class Changed:
    """A recorded episode that may not be skipped, and why (a key of :data:`WHY`)."""

    key: EpisodeKey
    why: str


def changed_keys(records: Sequence[Mapping[str, Any]], jobs: Sequence[SceneJob]) -> list[Changed]:
    """The recorded episodes of ``jobs`` whose episode or scene differs from the record's
    (records of episodes not in ``jobs`` are left alone)."""
    now = {
        (e.scene, e.id): (e.fingerprint, job.scene_fingerprint)
        for job in jobs
        for e in job.episodes
    }
    out = []
    for r in records:
        key = (str(r["scene"]), str(r["episode_id"]))
        if key not in now:
            continue
        episode_fp, scene_fp = now[key]
        stored_episode, stored_scene = r.get("episode_fingerprint"), r.get("scene_fingerprint")
        if stored_episode is None or stored_scene is None:
            out.append(Changed(key, "unknown"))
        elif stored_episode != episode_fp:
            out.append(Changed(key, "episode"))
        elif scene_fp and stored_scene != scene_fp:
            out.append(Changed(key, "scene"))
    return out


def check_unchanged(directory: Path, changed: Sequence[Changed]) -> None:
    """ResultsError naming the changed episodes (one line), when there are any."""
    if not changed:
        return
    shown = ", ".join(f"{scene}/{eid} ({WHY[c.why]})" for c in changed[:MAX_LISTED]
                      for scene, eid in [c.key])  # fmt: skip
    more = f" and {len(changed) - MAX_LISTED} more" if len(changed) > MAX_LISTED else ""
    raise ResultsError(
        f"{directory} holds records of {len(changed)} episode(s) that are not the episodes "
        f"to run now: {shown}{more}. Pass --rerun-changed to run them again (their new "
        "records replace the old), or give another --out"
    )
