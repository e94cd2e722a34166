format: aonav-case-1
name: overhanging-top-2
description: "a path under a table top whose legs are far apart: the body hits the top"
source: aonav corpus (generated)
tags: [overhanging_tops]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
