format: aonav-case-1
name: sloped-floor-2
description: "a steep 0.45 m wedge over 0.6 m: a path across it hits its slope"
source: aonav corpus (generated)
tags: [sloped_floors]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
