"""The policies: CLIP-Nav and Seq CLIP-Nav, the value map and the random walk.

:mod:`~.base` is the scaffolding the instruction-following policies share (breakdown,
keyphrase schedule, activity threshold, navmap cache); each policy's config lives beside
it. Policies build on :mod:`navigator.mapping`, never the other way round.
"""
