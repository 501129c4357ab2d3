"""The layout of a clipnav recording: entity paths, timelines, colours, the blueprint.

Entity paths (``<view>`` is front, left, back, right)::

    world                            Z-up frame                                  static
    world/scene/<group>/<kind>       compiled geoms: structure, furniture, decor,
                                     ceiling (hidden in the 3D view); box, cylinder... static
    world/objects, world/goal        scene.json object boxes; the goal's box (+ /point) static
    world/reference                  reference path                              static
    world/trajectory, world/waypoint trajectory so far, chosen waypoint
    world/robot                      Transform3D of the base (x, y, yaw)
    world/robot/body/<kind>          the robot's geoms                           static
    world/robot/cam_<view>           camera mount Transform3D + Pinhole          static
    world/robot/cam_<view>/image     JPEG (or raw) RGB; ./depth uint16 mm when asked
    map/occupancy                    top-down map image, 1 px = 1 cell           static
    map/rooms, map/reference, map/goal                                          static
    map/trajectory, map/waypoint, map/robot, map/heading   (pixel coordinates)
    map/value, map/frontiers         value map over explored cells, frontiers with
                                     their utility (map-building navigators)
    scores/kgs/<view>, scores/ac, scores/sgs, metrics/<name>   Scalars
    log/instruction, log/keyphrase, log/decision, log/backtrack, log/stop, log/metrics
"""

from __future__ import annotations

import rerun.blueprint as rrb
from clipnav.sim.robot import CAMERA_NAMES

APPLICATION_ID = "clipnav"
STEP = "step"
SIM_TIME = "sim_time"

TRAJECTORY = (230, 120, 0)
REFERENCE = (40, 170, 60)
GOAL = (20, 200, 60)
WAYPOINT = (60, 120, 255)
FRONTIER = (0, 220, 255)
VIEW_COLORS = ((228, 26, 28), (55, 126, 184), (77, 175, 74), (152, 78, 163))
MAP_OCCUPIED, MAP_FREE, MAP_NAVIGABLE = (60, 60, 66), (180, 180, 184), (236, 236, 236)


def blueprint() -> rrb.Blueprint:
    """The four camera views over the scores on the left; the 3D view over the map, the
    text log and the metrics on the right; the time panel on ``step``. Hidden until
    switched on in the viewer: depth over the camera images, the ceiling and the
    scene.json object boxes in the 3D view."""
    hidden = rrb.EntityBehavior(visible=False)
    cameras = rrb.Grid(
        *(
            rrb.Spatial2DView(
                origin=f"world/robot/cam_{n}",
                name=n,
                overrides={f"/world/robot/cam_{n}/depth": hidden},
            )
            for n in CAMERA_NAMES
        ),
        grid_columns=2,
    )
    scores = rrb.TimeSeriesView(origin="scores", name="scores: KGS per view, AC, SGS")
    world = rrb.Spatial3DView(
        origin="world",
        name="3D",
        overrides={"/world/scene/ceiling": hidden, "/world/objects": hidden},
    )
    logs = rrb.Vertical(
        rrb.TextLogView(origin="log", name="log"),
        rrb.TimeSeriesView(origin="metrics", name="metrics"),
        row_shares=[3, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(cameras, scores, row_shares=[3, 2]),
            rrb.Vertical(world, rrb.Horizontal(rrb.Spatial2DView(origin="map", name="map"), logs)),
        ),
        rrb.TimePanel(timeline=STEP),
        collapse_panels=True,
    )
