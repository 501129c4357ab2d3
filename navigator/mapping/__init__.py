"""What the policies build on the navmap: explored cells, frontiers, value grids,
back-projection, planning, instances, waypoint candidates and the approach goal.

Nothing here decides an action; :mod:`navigator.policies` does, from these pieces.
"""
