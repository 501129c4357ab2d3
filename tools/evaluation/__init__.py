"""Running episodes: one episode, success and metrics, many episodes resumable, in parallel."""
