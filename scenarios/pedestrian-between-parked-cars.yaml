# A pedestrian steps out from the sidewalk through a gap in a row of parked cars.
name: pedestrian-between-parked-cars
description: >-
  A pedestrian waiting behind a row of parked cars steps out through a 1.5 m gap into the
  ego's lane; the cars hide them until they are 1 m from the lane.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 40          # x = -30
  speed_mps: 8
agents:
  # Parked cars along the south parking lane (centre line y = -4.7), nose east.
  - {id: 1, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-18, -4.7], heading_deg: 0}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-12.1, -4.7], heading_deg: 0}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 5.0, width_m: 2.0,
     pose: {center: [-6, -4.65], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [0, -4.7], heading_deg: 0}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [6, -4.7], heading_deg: 0}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [12, -4.75], heading_deg: 0}}
  # The pedestrian: waits on the sidewalk at x = 3, then crosses the road northwards.
  - id: 10
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[3, -7.15], [3, 7.15]]}
    speed_mps: 1.4
    start_time_s: 0.4
expectations:
  no_collision: true
  min_progress_m: 20
