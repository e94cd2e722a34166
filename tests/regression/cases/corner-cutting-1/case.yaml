format: aonav-case-1
name: corner-cutting-1
description: the model's path cuts the corner of a sofa between two free waypoints
source: aonav corpus (generated)
tags: [corner_cutting]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
