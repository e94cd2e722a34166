format: aonav-case-1
name: narrow-doorway-2
description: a 0.18 m doorway in a wall across the room; robot 0.2 m wide, padding 0 m
source: aonav corpus (generated)
tags: [narrow_doorways]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
config:
  robot: {padding: 0}
