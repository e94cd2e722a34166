format: aonav-case-1
name: uneven-floor-2
description: a path whose last waypoint is a marker on a 0.45 m high bench top, above the robot's floor
source: aonav corpus (generated)
tags: [sloped_floors]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
