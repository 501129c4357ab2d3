"""Speed: `clipnav bench` (floors.py: rows against bare library calls; throughput.py:
episodes per hour, reused by benchmarks/; report.py: the command)."""
