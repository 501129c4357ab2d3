"""What a REVERIE-style instruction asks the robot to do at its target, per object category."""

from __future__ import annotations

ACTIVITIES: dict[str, tuple[str, ...]] = {
    "towel rack": ("replace the towel on {o}", "hang a fresh towel on {o}"),
    "sink": ("clean {o}", "wipe down {o}"),
    "stove": ("clean {o}", "turn off {o}"),
    "fridge": ("open {o}", "take the milk out of {o}"),
    "lamp": ("turn off {o}", "switch on {o}"),
    "tv": ("turn off {o}", "switch off {o}"),
    "plant": ("water {o}",),
    "bed": ("make {o}",),
    "blanket": ("fold {o}",),
    "pillow": ("fluff {o}",),
    "toilet": ("clean {o}",),
    "bathtub": ("clean {o}", "scrub {o}"),
    "shower": ("clean {o}", "scrub {o}"),
    "mirror": ("wipe {o}", "clean {o}"),
    "sofa": ("vacuum {o}", "tidy the cushions on {o}"),
    "coffee table": ("wipe {o}", "clear {o}"),
    "table": ("wipe {o}", "set {o}"),
    "dining table": ("wipe {o}", "set {o}"),
    "desk": ("wipe {o}", "tidy {o}"),
    "counter": ("wipe {o}", "clean {o}"),
    "bookshelf": ("dust {o}",),
    "shelf": ("dust {o}",),
    "wardrobe": ("open {o}",),
    "nightstand": ("dust {o}",),
    "chair": ("push in {o}",),
    "office chair": ("push in {o}",),
    "cabinet": ("open {o}",),
    "dresser": ("open {o}",),
    "couch": ("vacuum {o}", "tidy the cushions on {o}"),
    "armchair": ("tidy the cushions on {o}",),
    "refrigerator": ("open {o}", "take the milk out of {o}"),
    "kitchen cabinet": ("open {o}",),
    "oven": ("clean {o}", "turn off {o}"),
    "microwave": ("clean {o}",),
    "kitchen counter": ("wipe {o}", "clean {o}"),
    "chest of drawers": ("open {o}",),
    "washing machine": ("empty {o}",),
    "picture": ("straighten {o}",),
    "cushion": ("fluff {o}",),
    "towel": ("fold {o}",),
    "curtain": ("open {o}", "close {o}"),
    "potted plant": ("water {o}",),
    "fireplace": ("clean {o}",),
    "stool": ("push in {o}",),
}
"""Activity templates per object category; ``{o}`` is the object reference. The names
after "dresser" are Matterport3D / HM3D categories that apartments do not use."""
GENERIC_ACTIVITIES: tuple[str, ...] = ("find {o}", "look for {o}")
"""Templates for a category without its own (``EpisodeGenConfig.generic_activities``)."""
