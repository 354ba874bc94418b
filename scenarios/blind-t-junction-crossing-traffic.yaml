# The ego turns left out of a side street at a T-junction whose corner buildings hide the main road.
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
  start_s: 40          # (1.75, -30): 18 m before the junction box
  speed_mps: 6
agents:
  # The hidden car: eastbound on the main road, straight through the junction.
  - id: 1
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [west_in_1, west_to_east_1, east_out_1]}
    start_s: 26
    speed_mps: 9.5
  # A second car further behind it.
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.4
    width_m: 1.8
    route: {lanes: [west_in_1, west_to_east_1, east_out_1]}
    start_s: 2
    speed_mps: 9.5
  # Westbound traffic that has already passed the junction (visible, no conflict).
  - id: 3
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [east_in_1, east_to_west_1, west_out_1]}
    start_s: 58
    speed_mps: 10
  # Cars parked along the main road's south kerb, west of the junction.
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-21, -4.7], heading_deg: 0}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.7, width_m: 1.9,
     pose: {center: [-27, -4.7], heading_deg: 0}}
  # A pedestrian on the sidewalk of the side street.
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
