"""Choose CLIP-Nav's thresholds for a grounder on seen-style scenes it was not trained on
(never on the benchmark), and store them with the run (``RUN/thresholds.json``).

The rule, on grounding data of style-A scenes in the seen style's own appearance whose
layouts the grounder never saw (``--scene`` data of ``clipnav apartment --seed 1100..
--episodes K`` scenes; a layout of the run's training data, in any appearance, is refused:
a grounder's scores on views like its training views are higher than on new layouts), per
pose the best of the four views' scores, as the navigator compares them:

- ``kgs_threshold`` (a keyphrase is grounded: move on): keyphrases "<nav verb> the <room>"
  with the episodes' navigation verbs; a pose is positive when the robot stands in a room
  of that type. The threshold maximising F1.
- ``ac_threshold`` (the activity is grounded: stop): "<verb> the <colour> <category>";
  positive when a view shows that object (``labels.shows``), negative when no view shows
  any of it. The threshold maximising F0.5: a false stop ends the episode, a miss only
  costs steps, so precision weighs double.
- ``candidate_threshold`` (the value map, and CLIP-Nav with ``--verify``, take a target as
  a candidate to approach and verify): the same cases, the threshold maximising F2. The
  verification before the stop (:mod:`navigator.mapping.verify`) gives the precision, so
  here recall weighs double.
- ``ac_thresholds``: the same rule per object category, for categories with
  ``MIN_OBJECT_CASES`` positive and negative cases. With ``--object-thresholds`` the
  navigator stops at an object's own threshold for an activity that names it (the single
  one otherwise); a grounder's scores run higher for some objects than for others.
- ``sgs_threshold`` keeps the defaults' ratio to ``kgs_threshold`` (0.25 / 0.6).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.precision import Precision
from clipnav.navigator.scorers.run_dir import RunDir
from clipnav.sim.apartment.generate import SUFFIXES
from clipnav.tools.episodes.apartment import ACTIVITIES, NAV_VERBS
from clipnav.tools.grounding.evaluate import clip_score_fn, learned_scorer, phrases_for
from clipnav.tools.grounding.labels import Query, shows
from clipnav.tools.grounding.shards import DataError, GroundingData, load_data

DEFAULTS = ClipNavConfig()
MIN_OBJECT_CASES = 20
"""An object gets its own activity threshold when it has this many positive cases and as
many negative ones in the calibration data (a case: one pose and one of the object's
activity phrases, one per colour it comes in)."""
SGS_RATIO = DEFAULTS.sgs_threshold / DEFAULTS.kgs_threshold


def best_threshold(scores: np.ndarray, positive: np.ndarray, beta: float) -> tuple[float, float]:
    """(threshold, F-beta) maximising F-beta of ``scores >= threshold`` over candidate
    thresholds at the observed scores. F_beta = (1 + b^2) P R / (b^2 P + R)."""
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(positive, dtype=bool)
    if not y.any() or y.all():
        raise DataError(f"calibration needs positives and negatives, got {int(y.sum())}/{len(y)}")
    order = np.argsort(-s, kind="stable")
    s, y = s[order], y[order]
    tp = np.cumsum(y)
    fp = np.cumsum(~y)
    last = np.r_[s[1:] != s[:-1], True]  # thresholds between distinct scores
    tp, fp, cand = tp[last], fp[last], s[last]
    precision = tp / (tp + fp)
    recall = tp / y.sum()
    b2 = beta * beta
    f = np.where(tp > 0, (1 + b2) * precision * recall / (b2 * precision + recall + 1e-12), 0.0)
    k = int(np.argmax(f))
    return float(cand[k]), float(f[k])


def _pose_rows(data: GroundingData, idx: np.ndarray) -> list[list[int]]:
    groups: dict[tuple[str, tuple[float, float, float]], list[int]] = {}
    for i in idx:
        r = data.records[int(i)]
        groups.setdefault((r.scene, r.pose), []).append(int(i))
    return [g for g in groups.values() if len(g) == 4]


def calibrate(score_fn: Any, data: GroundingData) -> dict[str, Any]:
    """Thresholds by the module's rule from a score function on calibration data."""
    idx = np.arange(len(data.records))
    poses = _pose_rows(data, idx)
    flat = np.array([i for g in poses for i in g], dtype=np.int64)
    rooms = sorted({p.query.name for p in phrases_for(data) if p.type == "room"})
    room_phrases = [(f"{v.lower()} the {r}", r) for r in rooms for v in NAV_VERBS]
    acts = [p for p in phrases_for(data) if p.type == "activity"]
    texts = [t for t, _ in room_phrases] + [p.text for p in acts]
    scores = score_fn(flat, texts).reshape(len(poses), 4, len(texts)).max(axis=1)
    k_s, k_y = [], []
    for col, (_, room) in enumerate(room_phrases):
        for row, g in enumerate(poses):
            rec, things = data.records[g[0]], data.things(g[0])
            here = things.get(rec.camera_room or "")
            k_s.append(scores[row, col])
            k_y.append(here is not None and here.name == room)
    a_s, a_y, a_obj = [], [], []
    for j, p in enumerate(acts):
        col = len(room_phrases) + j
        anything = Query("object", p.query.name)
        for row, g in enumerate(poses):
            truth = [shows(data.records[i], data.things(i), p.query) for i in g]
            if any(t is True for t in truth):
                positive = True
            elif all(shows(data.records[i], data.things(i), anything) is False for i in g):
                positive = False
            else:
                continue  # another of its kind, or a little of it, in view: neither
            a_s.append(scores[row, col])
            a_y.append(positive)
            a_obj.append(p.query.name)
    kgs, f1 = best_threshold(np.array(k_s), np.array(k_y), beta=1.0)
    ac, f05 = best_threshold(np.array(a_s), np.array(a_y), beta=0.5)
    candidate, f2 = best_threshold(np.array(a_s), np.array(a_y), beta=2.0)
    per_object = object_thresholds(np.array(a_s), np.array(a_y), np.array(a_obj))
    return {
        "kgs_threshold": round(kgs, 4),
        "ac_threshold": round(ac, 4),
        "sgs_threshold": round(kgs * SGS_RATIO, 4),
        "candidate_threshold": round(candidate, 4),
        "kgs_f1": round(f1, 4),
        "ac_f05": round(f05, 4),
        "candidate_f2": round(f2, 4),
        "kgs_cases": [int(np.sum(k_y)), len(k_y)],
        "ac_cases": [int(np.sum(a_y)), len(a_y)],
        "ac_thresholds": {k: v["threshold"] for k, v in per_object.items()},
        "ac_objects": per_object,
        "rule": "tools.grounding.calibrate: kgs max F1 (robot in the room), ac max F0.5 "
        "(a view shows the object), candidate max F2 (the same cases), per object where it has "
        f"{MIN_OBJECT_CASES} positive and negative cases, sgs = kgs * 0.25 / 0.6; best of "
        "four views per pose",
    }


def object_thresholds(
    scores: np.ndarray, positive: np.ndarray, objects: np.ndarray
) -> dict[str, dict[str, Any]]:
    """Object -> {threshold, f05, cases: [positives, all]}: the F0.5-best activity
    threshold over that object's cases, for objects with at least MIN_OBJECT_CASES
    positive and negative cases (the others keep the single threshold)."""
    out: dict[str, dict[str, Any]] = {}
    for name in sorted(set(objects.tolist())):
        m = objects == name
        pos = int(positive[m].sum())
        if min(pos, int(m.sum()) - pos) < MIN_OBJECT_CASES:
            continue
        t, f = best_threshold(scores[m], positive[m], beta=0.5)
        out[str(name)] = {
            "threshold": round(t, 4),
            "f05": round(f, 4),
            "cases": [pos, int(m.sum())],
        }
    return out


def layout_name(scene: str) -> str:
    """A generated apartment's name without its appearance suffix
    ("apartment_A_1001_rand" -> "apartment_A_1001"): scenes of one seed share a layout."""
    for suffix in sorted(SUFFIXES.values(), key=len, reverse=True):
        if suffix and scene.endswith(suffix):
            return scene[: -len(suffix)]
    return scene


def _trained_layouts(run: Path) -> set[str]:
    return {layout_name(s) for s in RunDir(Path(run)).read_card().get("data_scenes", [])}


def calibrate_run(run: Path, data_dir: Path, precision: Precision = "auto") -> dict[str, Any]:
    """Calibrate a run directory's grounder on ``data_dir`` and write RUN/thresholds.json.

    The grounder scores at inference ``precision`` (``auto``: what ``clipnav eval`` runs
    on this machine, so that the thresholds fit the scores navigation will see); the
    thresholds record the one that ran (``precision``) and why."""
    RunDir(Path(run)).check()  # its files, before the data is read
    data = load_data(Path(data_dir))
    trained = _trained_layouts(run)
    seen = sorted(n for n in data.scenes if layout_name(n) in trained)
    if seen:
        raise DataError(
            f"calibration scenes {seen} have layouts {Path(run).name} was trained on; "
            "calibrate on seeds outside its training data (e.g. clipnav apartment --seed 1100)"
        )
    styles = sorted({e.style for e in data.scenes.values()})
    if styles != ["A"]:
        raise DataError(
            f"calibration data must be seen-style (style A) scenes only, got styles {styles}"
        )
    bench = [e.name for e in data.scenes.values() if e.split in ("seen", "unseen")]
    if bench:
        raise DataError(f"calibration data holds benchmark scenes {bench}; use training seeds")
    scorer, choice = learned_scorer(run, precision)
    result = calibrate(clip_score_fn(scorer, data), data)
    result["precision"] = choice.precision
    result["precision_reason"] = choice.reason
    result["data"] = str(Path(data_dir).resolve())
    result["scenes"] = sorted(data.scenes)
    RunDir(Path(run)).write_thresholds(result)
    return result


__all__ = [
    "ACTIVITIES",
    "MIN_OBJECT_CASES",
    "best_threshold",
    "calibrate",
    "calibrate_run",
    "object_thresholds",
]
