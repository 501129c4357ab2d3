"""A grounder that learns: image-caption data from rendered views, open_clip training,
grounding evaluation and threshold calibration.

``data`` renders views and writes shards (``labels`` says what a view shows, ``captions``
words it), ``train`` trains an open_clip model with ``open_clip.ClipLoss``, ``evaluate``
measures ROC AUC and four-view top-1 per phrase type, ``calibrate`` chooses the navigation
thresholds on seen-style training scenes. A trained run directory is loaded for navigation
by :mod:`navigator.scorers.learned`.
"""
