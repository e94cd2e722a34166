format: aonav-case-1
name: uneven-floor-1
description: a 5 cm rug edge (below the robot's 10 cm clearance) and a 0.3 m step
source: aonav corpus (generated)
tags: [sloped_floors]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
