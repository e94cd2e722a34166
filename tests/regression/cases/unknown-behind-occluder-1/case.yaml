format: aonav-case-1
name: unknown-behind-occluder-1
description: a path into space hidden by a cabinet, where a plant stands; unknown space counts as occupied
source: aonav corpus (generated)
tags: [unknown_space]
map: map.bt
scene: scene.obj
config:
  validator: {unknown: occupied}
