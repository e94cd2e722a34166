format: aonav-case-1
name: narrow-corridor-2
description: a 0.4 m wide corridor between two walls from x = 0.8 to 3.2 m
source: aonav corpus (generated)
tags: [narrow_corridors]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
