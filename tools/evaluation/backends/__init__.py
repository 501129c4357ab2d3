"""Where episodes run: local worker processes or Ray actors, behind one task queue."""
