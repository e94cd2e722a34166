format: aonav-case-1
name: unknown-behind-occluder-2
description: "a path into space hidden by a cabinet, where a plant stands: under the shipped blind_region policy unobserved space outside the cameras' blind region is an obstacle"
source: aonav corpus (generated)
tags: [unknown_space]
map: map.bt
viewpoint: [0, 0, 0, 0]
scene: scene.obj
