"""Seq CLIP-Nav's backtracking, continuous-space variant: return to where the trail began.

The paper backtracks ``k`` nodes when the Sequence Grounding Score (the mean KGS over the
last ``n`` nodes) of the *current* keyphrase falls below a threshold. In this setting that
almost never fires, and when it does it seldom helps: a keyphrase is dropped the moment
it is grounded (KGS >= threshold advances to the next one), so its SGS is never "found,
then lost"; the next keyphrase scores ~0 until its target is in view; and the activity
stops the episode once it is grounded. What actually goes wrong is that after grounding a
keyphrase (usually the room) the robot wanders away from it while it searches for the
next target.

So the trail to follow is the last *grounded* keyphrase: the anchor is the node where it
was grounded, and its SGS is the mean over the last ``n`` nodes of that keyphrase's best
view score. When it falls below the threshold the robot has left the region where the
keyphrase was seen: it drives back to the anchor (a few straight segments along the
navmap path) and the abandoned nodes are excluded from later choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class AnchorTrail:
    """The anchor of the last grounded keyphrase and the trail walked since."""

    position: tuple[float, float]
    phrase: str
    scores: list[float] = field(default_factory=list)
    nodes: list[tuple[float, float]] = field(default_factory=list)

    def lost(self, here: tuple[float, float], score: float, window: int, threshold: float) -> bool:
        """Record this node's anchor-phrase score; True (and the trail restarts) when the
        mean of the last ``window`` scores is below ``threshold``."""
        self.scores.append(float(score))
        self.nodes.append(here)
        if len(self.scores) < window:
            return False
        if sum(self.scores[-window:]) / window >= threshold:
            return False
        self.scores.clear()
        return True
