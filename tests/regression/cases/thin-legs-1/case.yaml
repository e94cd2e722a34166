format: aonav-case-1
name: thin-legs-1
description: a chair of thin legs and no seat low enough to stop the robot's feet
source: aonav corpus (generated)
tags: [thin_legs]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
