"""Pictures and recordings: Rerun traces and replay, figures of views and maps."""
