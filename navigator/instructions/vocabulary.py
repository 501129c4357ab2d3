"""Word lists of the rule-based breakdown (lower case), kept apart from the rules that use them."""

from __future__ import annotations

# fmt: off
ACTIVITY_VERBS = frozenset([
    "clean", "replace", "open", "close", "shut", "wipe", "water", "bring", "fold", "put",
    "place", "remove", "wash", "dust", "vacuum", "sweep", "mop", "scrub", "polish", "empty",
    "fill", "hang", "carry", "fetch", "grab", "lift", "push", "pull", "unplug", "plug", "tidy",
    "straighten", "arrange", "feed", "light", "set", "check", "adjust", "flip", "throw", "pour",
    "change", "refill", "organize", "organise", "pick", "collect", "dry", "iron", "sit", "lie",
    "read", "find", "locate", "look", "search", "inspect", "examine", "use", "touch", "count",
    "fluff", "clear", "make", "take", "switch", "rinse", "scrape", "roll", "rearrange", "give",
    "tear", "flush", "brush", "select", "pickup", "hand", "deliver", "retrieve", "fix",
    "repair", "tighten", "rotate", "lower", "raise", "unfold", "reposition", "store", "spray",
    "lock", "unlock", "tuck", "smooth", "play", "watch", "cook", "heat", "press", "hold",
    "stack", "sort", "shake", "test", "see",
])
NAVIGATION_VERBS = frozenset([
    "go", "walk", "enter", "exit", "leave", "head", "proceed", "continue", "turn", "cross",
    "pass", "follow", "climb", "descend", "ascend", "approach", "stop", "wait", "come",
    "travel", "navigate", "return", "step", "run", "keep", "veer", "face", "reach", "move",
    "take", "make", "get", "stand", "stay", "stopping", "halt",
])
# Verbs that only stop the robot: their clause names where to stop ("wait by the shower").
STOP_VERBS = frozenset(["stop", "wait", "stand", "stay", "halt", "stopping", "waiting"])
FILLERS = frozenset([
    "please", "now", "then", "and", "first", "next", "finally", "also", "just", "kindly",
])
ORDER_FILLERS = frozenset(["first", "next", "then", "finally"])  # fillers only before a verb
PARTICLES = frozenset([
    "down", "up", "back", "straight", "ahead", "forward", "left", "right", "out", "over",
    "around", "in", "inside", "again", "away",
])
DETERMINERS = frozenset([
    "the", "a", "an", "your", "my", "this", "that", "these", "those", "its", "their", "our",
])
FUNCTION_WORDS = frozenset([
    "the", "a", "an", "your", "my", "this", "that", "of", "to", "on", "in", "at", "by", "and",
    "with", "into", "onto", "for", "from", "its", "or", "these", "those", "their", "our",
    "both", "all", "way", "you", "can", "there", "here", "it", "them", "time", "one", "more",
    "once", "is", "are", "which", "as", "far", "until", "when", "where",
])
PRONOUNS = frozenset(["it", "them", "there", "here", "that", "this", "me", "you", "itself"])
# Prepositions, longest first; the relation decides the order in the "steps" method.
CONTAINER = ("inside of", "inside", "within", "in")
LANDMARK = (
    "to the left of", "to the right of", "on the left of", "on the right of", "in front of",
    "on top of", "at the end of", "next to", "close to", "across from", "beside", "besides",
    "near", "by", "on", "at", "behind", "under", "underneath", "beneath", "above", "below",
    "between", "opposite", "beyond", "outside of", "outside", "after", "adjacent to",
    "closest to", "nearest to", "nearest", "closest", "near to", "alongside",
)
PATH = ("through", "past", "across", "along", "via", "down", "up", "around")
GOAL = ("to", "into", "onto", "toward", "towards")
SOURCE = ("out of", "from")
ATTRIBUTE = ("with",)
# Nouns that make a container a room ("enter the bathroom" vs "go to the cabinet"); they
# cover sim.scene.ROOM_TYPES (not imported: sim.scene imports mujoco before sim.gl runs).
ROOM_WORDS = frozenset([
    "room", "kitchen", "bedroom", "bathroom", "office", "hallway", "hall", "corridor",
    "closet", "garage", "lounge", "toilet", "laundry", "pantry", "study", "foyer",
    "restroom", "familyroom", "gym", "porch", "patio", "deck", "terrace", "balcony",
    "entryway", "library", "den", "basement", "attic",
])
# Participles that only link a noun to its place ("the picture hanging above the toilet").
LINK_PARTICIPLES = frozenset([
    "located", "placed", "situated", "positioned", "hanging", "sitting", "standing", "lying",
    "found", "kept", "mounted", "attached",
])
# fmt: on
RELATION: dict[str, str] = {
    **{p: "container" for p in CONTAINER},
    **{p: "landmark" for p in LANDMARK},
    **{p: "path" for p in PATH},
    **{p: "goal" for p in GOAL},
    **{p: "source" for p in SOURCE},
    **{p: "attribute" for p in ATTRIBUTE},
}
PREPOSITIONS: tuple[tuple[str, ...], ...] = tuple(
    sorted((tuple(p.split()) for p in RELATION), key=len, reverse=True)
)
# One-word prepositions: the words a noun phrase cannot end with or follow a determiner.
PREPOSITION_WORDS = frozenset(p for p in RELATION if " " not in p) | {"out", "of"}
ORDINAL_WORDS: dict[str, int] = {
    **{w: n for n, w in enumerate(("first", "second", "third", "fourth", "fifth"), start=1)},
    **{w: n for n, w in enumerate(("1st", "2nd", "3rd", "4th", "5th"), start=1)},
}
"""Ordinal words and their numbers ("the second bedroom": the instructions' and episodes' one
list)."""
