format: aonav-case-1
name: drop-off-1
description: "a 1.0 x 1.0 m stairwell opening, 1 m deep: a straight segment between two supported points crosses it"
source: aonav corpus (generated)
tags: [drop_offs]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
