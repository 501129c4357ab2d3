"""The landmarks an instruction names: rooms, objects and floor levels, by a word list.

This is the yardstick of the breakdown's quality (:mod:`navigator.instructions.quality`):
a landmark named in the Navigation Component should reach a keyphrase. Multi-word names
("living room", "trash can") match before their last word; plurals match their singular
("couches" -> "couch"). Levels are named ones only ("level 1", "the first floor");
"upstairs" is a direction and becomes a navigator hint instead.
"""

from __future__ import annotations

import re

# fmt: off
ROOMS = frozenset([
    "living room", "dining room", "family room", "familyroom", "sitting room", "media room",
    "tv room", "game room", "rec room", "workout room", "laundry room", "utility room",
    "guest room", "powder room", "meeting room", "gym room", "dinning room", "room",
    "bedroom", "bathroom", "restroom", "toilet", "kitchen", "office", "hallway", "hall",
    "corridor", "closet", "walk-in closet", "garage", "lounge", "pantry", "study", "foyer",
    "entryway", "porch", "patio", "deck", "terrace", "balcony", "gym", "library", "stairs",
    "staircase", "stairway", "landing", "basement", "attic", "spa", "sauna", "den",
    "nursery", "kitchen area", "laundry", "classroom", "bar",
])
OBJECTS = frozenset([
    "chair", "armchair", "office chair", "rocking chair", "door", "doorway", "front door",
    "table", "dining table", "coffee table", "end table", "picture", "painting", "photo",
    "cabinet", "cupboard", "cushion", "pillow", "window", "sofa", "couch", "bed", "curtain",
    "dresser", "drawer", "plant", "sink", "ceiling", "stool", "towel", "towel rack", "mirror",
    "tv", "television", "monitor", "shower", "column", "pillar", "bathtub", "bath tub", "tub",
    "counter", "countertop", "counter top", "fireplace", "lamp", "chandelier", "railing",
    "shelf", "shelves", "shelving", "bookshelf", "bookcase", "blinds", "desk", "bench",
    "weight bench", "rug", "carpet", "mat", "vent", "fridge", "refrigerator", "stove", "oven",
    "microwave", "island", "wardrobe", "nightstand", "basket", "bin", "trashcan", "trash can",
    "bidet", "grill", "ball", "piano", "clock", "vase", "statue", "sculpture", "cup", "bowl",
    "box", "hanger", "rack", "rod", "wall", "floor", "fan", "shoe", "clothes", "book",
    "blanket", "entrance", "arch", "archway", "opening", "steps", "sink bowl",
    "toilet paper", "toilet brush", "bed frame", "light", "lights", "washer", "dryer",
    "hummingbird", "humming bird", "shelf unit", "workbench", "treadmill", "printer",
])
# fmt: on
_PHRASES: tuple[tuple[str, ...], ...] = tuple(
    sorted((tuple(p.split()) for p in ROOMS | OBJECTS), key=len, reverse=True)
)
_ORDINALS = "first|second|third|fourth|fifth|ground|top|upper|lower|main|bottom|1st|2nd|3rd|4th|5th"
_LEVEL = re.compile(
    rf"\b(?:level \d+|floor \d+|(?:{_ORDINALS}) (?:floor|level)"
    r"|\d+(?:st|nd|rd|th)? (?:floor|level))\b"
)


def _singular(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "sses", "xes")):
        return word[:-2]
    if word.endswith("s") and not word.endswith(("ss", "us")) and len(word) > 3:
        return word[:-1]
    return word


def _tokens(text: str) -> list[str]:
    return re.sub(r"[^a-z0-9'\- ]", " ", text.lower()).split()


def find_landmarks(text: str) -> list[str]:
    """The landmarks ``text`` names, in text order, each as the words that name it.

    >>> find_landmarks("go to the bathroom near the two front doors on level 1")
    ['bathroom', 'front doors', 'level 1']
    """
    words = _tokens(text)
    levels = {m.start(): m.group(0) for m in _LEVEL.finditer(" ".join(words))}
    out: list[str] = []
    i, offset = 0, 0
    while i < len(words):
        if offset in levels:
            level = levels[offset]
            out.append(level)
            n = len(level.split())
            offset += sum(len(w) + 1 for w in words[i : i + n])
            i += n
            continue
        for phrase in _PHRASES:
            n = len(phrase)
            got = words[i : i + n]
            if len(got) == n and (
                tuple(got) == phrase or tuple([*got[:-1], _singular(got[-1])]) == phrase
            ):
                out.append(" ".join(got))
                break
        else:
            n = 1
        offset += sum(len(w) + 1 for w in words[i : i + n])
        i += n
    return out


def is_landmark_word(word: str) -> bool:
    """Whether ``word`` is, or ends, a landmark name ("kitchen", "tables", "rack")."""
    return any(word == p[-1] or _singular(word) == p[-1] for p in _PHRASES)


def preserved(landmark: str, phrases: tuple[str, ...] | list[str]) -> bool:
    """Whether ``landmark`` (as :func:`find_landmarks` gives it) is named in some phrase."""
    target = landmark.split()
    for phrase in phrases:
        words = _tokens(phrase)
        for i in range(len(words) - len(target) + 1):
            if words[i : i + len(target)] == target:
                return True
    return False
