"""Results directories: the resumable store, summaries, the end-of-run report and plots."""
