format: aonav-case-1
name: sloped-floor-1
description: "a 0.15 m ramp over 1.2 m (7 deg): climbing it is free and supported"
source: aonav corpus (generated)
tags: [sloped_floors]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
