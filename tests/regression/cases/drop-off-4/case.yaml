format: aonav-case-1
name: drop-off-4
description: "a 0.5 m wide shaft: a straight segment between two supported points crosses it"
source: aonav corpus (generated)
tags: [drop_offs]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
