format: aonav-case-1
name: table-top-marker-1
description: a marker on a table top (the segmenter took it for floor) becomes a waypoint in the air
source: aonav corpus (generated)
tags: [table_top_markers]
map: map.bt
observation: views
scene: scene.obj
