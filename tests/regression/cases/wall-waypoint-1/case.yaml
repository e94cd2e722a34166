format: aonav-case-1
name: wall-waypoint-1
description: the last waypoint is a marker at the foot of the side wall, closer than the robot's radius
source: aonav corpus (generated)
tags: [wall_waypoints]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
