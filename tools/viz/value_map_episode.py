"""Draw one value-map episode: the picture of docs/RESULTS.md (docs/value_map.png).

    .venv/bin/python -m clipnav.tools.viz.value_map_episode SCENE EPISODE_ID OUT.png
        [--ac-threshold X]

Runs the episode with the semantic oracle (the evaluation's seed for it) and draws the
navmap, the final value over explored cells, the frontiers with their utility, the
trajectory and the goal (:func:`tools.viz.figures.value_map_figure`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from clipnav.sim import gl


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", type=Path, help="scene directory with episodes.json")
    p.add_argument("episode", help="episode id")
    p.add_argument("out", type=Path, help="PNG to write")
    p.add_argument("--ac-threshold", type=float, default=0.1)
    a = p.parse_args(argv)
    gl.configure()
    from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
    from clipnav.navigator.policies.value_map import ValueMapNavigator
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.episodes.episode import load_episodes
    from clipnav.tools.evaluation.prepare import prepare_episode
    from clipnav.tools.evaluation.tasks import episode_seed
    from clipnav.tools.viz.figures import value_map_figure

    spec = NavigatorSpec(
        navigator="value-map",
        scorer="semantic",
        clipnav=ClipNavConfig(ac_threshold=a.ac_threshold),
    )
    episodes = {e.id: e for e in load_episodes(a.scene / "episodes.json")}
    if a.episode not in episodes:
        p.error(f"no episode {a.episode!r} in {a.scene / 'episodes.json'}")
    ep = episodes[a.episode]
    with prepare_episode(spec, a.scene) as prepared:
        nav = prepared.navigator
        assert isinstance(nav, ValueMapNavigator)
        r = prepared.run(ep, seed=episode_seed(0, ep.scene, ep.id))
        title = (
            f'{ep.id}: "{ep.instruction}"  (value-map --ac-threshold {a.ac_threshold}, '
            f"semantic oracle; SR {int(r.metrics['success'])}, SPL {r.metrics['spl']:.2f})"
        )
        value_map_figure(
            prepared.env.navmap, nav.maps(), r.trajectory, ep.goal.position[:2], a.out, title=title
        )
    print(f"{r.stop_reason}, {len(r.decisions)} decisions; wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
