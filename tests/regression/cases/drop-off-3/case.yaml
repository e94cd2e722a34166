format: aonav-case-1
name: drop-off-3
description: "a 0.5 m drop-off: the floor ends at x = 2.6 m: a straight segment between two supported points crosses it"
source: aonav corpus (generated)
tags: [drop_offs]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
