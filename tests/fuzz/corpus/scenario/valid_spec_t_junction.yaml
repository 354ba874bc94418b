name: blind-t-junction-crossing-traffic
description: >-
  The ego rolls out of the south arm of a T-junction to turn left (west) while a car on the main
  road approaches from the west, hidden by the corner building until it is about 15 m away.
layout:
  kind: t-junction
  lanes_per_direction: 1
  crosswalks: false
ego:
  id: 0
  route: {lanes: [south_in_1, south_to_west_1, west_out_1]}
  start_s: 40
  speed_mps: 6
agents:
  - id: 1
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [west_in_1, west_to_east_1, east_out_1]}
    start_s: 26
    speed_mps: 9.5
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.4
    width_m: 1.8
    route: {lanes: [west_in_1, west_to_east_1, east_out_1]}
    start_s: 2
    speed_mps: 9.5
  - id: 3
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [east_in_1, east_to_west_1, west_out_1]}
    start_s: 58
    speed_mps: 10
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-21, -4.7], heading_deg: 0}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.7, width_m: 1.9,
     pose: {center: [-27, -4.7], heading_deg: 0}}
  - id: 6
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[7.15, -40], [7.15, -20]]}
    speed_mps: 1.3
expectations:
  no_collision: true
  min_progress_m: 10
