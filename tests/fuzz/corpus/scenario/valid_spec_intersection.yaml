name: truck-hides-oncoming-before-left-turn
description: >-
  The ego creeps into a four-way intersection to turn left while a 12 m truck waiting to turn
  left from the opposite side hides an oncoming car going straight in the lane beside it.
layout:
  kind: intersection
  lanes_per_direction: 2
  crosswalks: true
ego:
  id: 0
  route: {lanes: [south_in_2, south_to_west_2, west_out_2]}
  start_s: 54
  speed_mps: 4
  stops: [{at_s: 61, duration_s: 2.2}]
agents:
  - {id: 1, type: vehicle, behavior: parked, length_m: 12, width_m: 2.55,
     pose: {center: [-1.75, 11], heading_deg: -90}}
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [north_in_1, north_to_south_1, south_out_1]}
    start_s: 34.6
    speed_mps: 10
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-1.75, 25], heading_deg: -90}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [20, 5.25], heading_deg: 180}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-20, -5.25], heading_deg: 0}}
  - {id: 6, type: pedestrian, behavior: parked, length_m: 0.6, width_m: 0.6,
     pose: {center: [-11.5, 17.5], heading_deg: -90}}
expectations:
  no_collision: true
  min_progress_m: 5
