# A ball rolls into the street from the far sidewalk and a child runs after it.
name: child-runs-after-ball-between-parked-cars
description: >-
  A ball bounces off the far sidewalk between two parked cars and a child sprints after it,
  across the oncoming lane into the ego's lane; the parked cars hide the child until the last
  second.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 38          # x = -32
  speed_mps: 8.5
agents:
  # Cars parked along the north kerb (centre line y = 4.7, nose west): a 1.5 m gap at x = 3.
  - {id: 1, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-6.2, 4.7], heading_deg: 180}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [0, 4.7], heading_deg: 180}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [6, 4.7], heading_deg: 180}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 5.1, width_m: 2.05,
     pose: {center: [12.3, 4.65], heading_deg: 180}}
  # And along the south kerb.
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-14, -4.7], heading_deg: 0}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [14, -4.75], heading_deg: 0}}
  # The ball (an "other" object, 0.25 m) rolling south through the gap.
  - id: 20
    type: other
    behavior: walk
    length_m: 0.25
    width_m: 0.25
    route: {points: [[4.0, 7.3], [3.0, 5.0], [3.0, -7.5]]}
    speed_mps: 3.5
    start_time_s: 0.6
  # The child (0.4 m) waiting on the sidewalk behind the car at x = 6, then sprinting.
  - id: 21
    type: pedestrian
    behavior: walk
    length_m: 0.4
    width_m: 0.4
    route: {points: [[4.2, 7.4], [3.0, 5.0], [3.0, -7.5]]}
    speed_mps: 3
    start_time_s: 1.0
expectations:
  no_collision: true
  min_progress_m: 15
