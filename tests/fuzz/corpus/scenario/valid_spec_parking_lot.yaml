name: parking-lot-exit-blocked-view
description: >-
  The ego pulls forward out of a parking space and turns left into the aisle; the SUV parked in
  the next space hides a car driving along the aisle towards the ego's exit point.
layout:
  kind: parking-lot
  parking_rows: 4
  spaces_per_row: 10
  space_width_m: 2.6
  space_length_m: 5.2
  aisle_width_m: 7.0
ego:
  id: 0
  length_m: 4.6
  width_m: 1.9
  route:
    points: [[1.3, -1.3], [1.3, -6.95], [1.419, -7.856], [1.769, -8.7], [2.325, -9.425],
             [3.05, -9.981], [3.894, -10.331], [4.8, -10.45], [16.5, -10.45]]
  start_s: 0
  speed_mps: 2.0
agents:
  - {id: 1, type: vehicle, behavior: parked, length_m: 4.9, width_m: 2.0,
     pose: {center: [-1.3, -2.75], heading_deg: 90}}
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.85
    route: {lanes: [aisle_1_east]}
    start_s: 4
    speed_mps: 5
  - {id: 3, type: vehicle, behavior: parked, length_m: 5.0, width_m: 2.1,
     pose: {center: [-3.9, -2.65], heading_deg: 90}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [3.9, -2.6], heading_deg: 90}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [9.1, -2.6], heading_deg: -90}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-9.1, -2.6], heading_deg: 90}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-1.3, -14.8], heading_deg: -90}}
  - {id: 8, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [9.1, -14.8], heading_deg: -90}}
  - {id: 9, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-6.5, -14.8], heading_deg: -90}}
  - id: 10
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[14, -12.0], [6, -12.0]]}
    speed_mps: 1.2
expectations:
  no_collision: true
  min_progress_m: 5
