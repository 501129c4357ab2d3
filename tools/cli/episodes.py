"""`clipnav episodes make`, `episodes import`, `breakdown`, `breakdown-report`: the commands
that make, import or inspect episode files and instructions, each parser beside its
function."""

from __future__ import annotations

import argparse
from pathlib import Path

from clipnav.navigator.instructions import Breakdown, NavHint, break_down
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.tools.cli.options import Options
from clipnav.tools.episodes.apartment import EpisodeGenConfig
from clipnav.tools.episodes.breakdown_report import build_report, format_report, read_instructions
from clipnav.tools.episodes.datasets import import_episodes
from clipnav.tools.episodes.scene import make_episodes

RUN_HINT = (
    "--scorer semantic --out RESULTS (the segmentation oracle; --scorer clip needs CLIP "
    "weights, or --clip-pretrained RUN for a grounder trained here)"
)
"""The end of the `run them with: clipnav eval ...` hints: a scorer that runs anywhere."""
EPISODE_GEN = Options(EpisodeGenConfig, ("count", "seed", "split", "generic_activities"))
"""`episodes make`: the generator's choices."""


def cmd_episodes_make(a: argparse.Namespace) -> int:
    out = Path(a.out) if a.out else Path(a.scene) / "episodes.json"
    episodes, report = make_episodes(Path(a.scene), EPISODE_GEN.build(a), out, force=a.force)
    print(f"wrote {out}: {len(episodes)} episodes")
    print(report.text())
    for e in episodes[:3]:
        print(f"  {e.id}: {e.instruction[:72]}  ({e.shortest_path_length:.1f} m)")
    given = "" if a.out is None else f" --episodes-file {out}"
    print(f"run them with: clipnav eval --scene {a.scene}{given} {RUN_HINT}")
    return 0


def cmd_episodes_import(a: argparse.Namespace) -> int:
    episodes = import_episodes(
        scan=a.scan,
        out=Path(a.out),
        reverie=Path(a.reverie) if a.reverie else None,
        r2rce=Path(a.r2rce) if a.r2rce else None,
        connectivity=Path(a.connectivity) if a.connectivity else None,
        house=Path(a.house) if a.house else None,
        split=a.split,
        scene=a.scene_name,
        force=a.force,
    )
    kind = "REVERIE" if a.reverie else "R2R-CE"
    targets = sum(e.goal.object_id is not None for e in episodes)
    print(
        f"wrote {a.out}: {len(episodes)} {kind} episodes of scan {a.scan} "
        f"({targets} with a target object, {len(episodes) - targets} with a goal point)"
    )
    for e in episodes[:3]:
        print(f"  {e.id}: {e.instruction[:72]}  ({e.shortest_path_length:.1f} m)")
    print(f"run them with: clipnav eval --scene DIR --episodes-file {a.out} {RUN_HINT}")
    return 0


BREAKDOWN = Options(ClipNavConfig, ("breakdown", "max_words"), flags={"breakdown": "--method"})
"""`breakdown-report`: the keyphrase method and word limit, as CLIP-Nav uses them."""


def cmd_breakdown_report(a: argparse.Namespace) -> int:
    cfg = BREAKDOWN.build(a)
    path = Path(a.reverie or a.r2rce)
    texts = read_instructions(path, "reverie" if a.reverie else "r2rce")
    report = build_report(texts, path.name, method=cfg.breakdown, max_words=cfg.max_words)
    print(format_report(report, worst=a.worst))
    return 0


def _hint_text(hint: NavHint, n_keyphrases: int) -> str:
    what = {
        "turn": f"turn {hint.value}",
        "straight": "go straight",
        "level": f"go {hint.value} a level",
        "stop": f"stop at {hint.value!r}" if hint.value else "stop",
    }[hint.kind]
    i = hint.keyphrase_index
    when = "after the last keyphrase" if i >= n_keyphrases else f"during keyphrase {i + 1}"
    return f"{what} {when} (from {hint.text!r})"


def breakdown_lines(bd: Breakdown) -> list[str]:
    """NC, AC, keyphrases, hints and the stop phrase of ``bd``, one per line."""
    hints = [_hint_text(h, len(bd.keyphrases)) for h in bd.hints]
    return [
        f"NC: {bd.nc!r}",
        f"AC: {bd.ac!r}" if bd.ac else "AC: none (no separate activity)",
        f"keyphrases: {list(bd.keyphrases)}",
        "hints: " + ("; ".join(hints) if hints else "none"),
        f"stops when grounded: {bd.stop_phrase!r}",
    ]


def cmd_breakdown(a: argparse.Namespace) -> int:
    cfg = BREAKDOWN.build(a)
    bd = break_down(a.text, method=cfg.breakdown, max_words=cfg.max_words)
    print(f"method {cfg.breakdown}, max_words {cfg.max_words}")
    print("\n".join(breakdown_lines(bd)))
    return 0


def add_episodes(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser(
        "episodes", help="episode files: make them for any scene, or import REVERIE / R2R-CE"
    )
    esub = s.add_subparsers(dest="episodes_command", required=True)
    e = esub.add_parser(
        "make", help="REVERIE-style, true-by-construction episodes for a scene with rooms, objects"
    )
    e.add_argument("--scene", required=True, help="scene directory")
    EPISODE_GEN.add(e)
    e.add_argument("--out", default=None, help="episodes file (default: SCENE/episodes.json)")
    e.add_argument(
        "--force", action="store_true", help="replace an existing episodes file (default: refuse)"
    )
    e.set_defaults(func=cmd_episodes_make)
    e = esub.add_parser("import", help="REVERIE or R2R-CE -> clipnav episodes (no mesh needed)")
    src = e.add_mutually_exclusive_group(required=True)
    src.add_argument("--reverie", help="REVERIE_<split>.json")
    src.add_argument("--r2rce", help="R2R-CE <split>.json or .json.gz")
    e.add_argument("--connectivity", help="folder with <scan>_connectivity.json (REVERIE)")
    e.add_argument("--house", help="the scan's .house: REVERIE targets, R2R-CE goal rooms")
    e.add_argument("--scan", required=True, help="Matterport scan id, e.g. ac26ZMwG7aT")
    e.add_argument("--out", required=True, help="episodes file to write, FILE.json")
    e.add_argument("--split", default=None, help="split name (default: from the file name)")
    e.add_argument("--scene-name", default=None, help="scene name (default: the scan id)")
    e.add_argument(
        "--force", action="store_true", help="replace an existing episodes file (default: refuse)"
    )
    e.set_defaults(func=cmd_episodes_import)


def add_breakdown(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("breakdown", help="break one instruction down: NC, AC, keyphrases, hints")
    s.add_argument("text", help="the instruction, quoted")
    BREAKDOWN.add(s)
    s.set_defaults(func=cmd_breakdown)


def add_breakdown_report(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser(
        "breakdown-report",
        help="how well the instruction breakdown keeps the landmarks of a REVERIE / R2R-CE file",
    )
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--reverie", help="REVERIE_<split>.json")
    src.add_argument("--r2rce", help="R2R-CE <split>.json or .json.gz")
    BREAKDOWN.add(s)
    s.add_argument("--worst", type=int, default=5, help="how many worst examples to show")
    s.set_defaults(func=cmd_breakdown_report)
