# A busy four-way intersection: the ego goes straight while a car runs the red from the left.
name: dense-intersection
description: >-
  The ego drives straight through a busy two-lane intersection; a car from the west runs the red
  light in the kerb lane, hidden first by the corner building and then by the cars waiting at
  the west stop line and the truck waiting to turn left beside the ego.
layout:
  kind: intersection
  lanes_per_direction: 2
  crosswalks: true
ego:
  id: 0
  route: {lanes: [south_in_1, south_to_north_1, north_out_1]}   # x = 5.25, northbound
  start_s: 30          # y = -40
  speed_mps: 8
agents:
  # The red-light runner: eastbound in the west arm's kerb lane (y = -5.25), straight on.
  - id: 1
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [west_in_1, west_to_east_1, east_out_1]}
    start_s: 34
    speed_mps: 11
  # A car stopped at the west stop line in the inner lane.
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-18.6, -1.75], heading_deg: 0}}
  # The box truck waiting to turn left in the ego's neighbouring lane, and a car behind it.
  - {id: 3, type: vehicle, behavior: parked, length_m: 10, width_m: 2.55,
     pose: {center: [1.75, -21.5], heading_deg: 90}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [1.75, -33], heading_deg: 90}}
  # An oncoming left-turner waiting in the junction box.
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-1.75, 9.5], heading_deg: -100}}
  # Cars stopped at the east stop line.
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [18.6, 5.25], heading_deg: 180}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [25.5, 5.25], heading_deg: 180}}
  - {id: 8, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [18.6, 1.75], heading_deg: 180}}
  # Oncoming traffic going straight south in the kerb lane, well clear of the ego.
  - id: 9
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [north_in_1, north_to_south_1, south_out_1]}
    start_s: 20
    speed_mps: 8
  # Pedestrians waiting at the corners and walking along the sidewalks.
  - {id: 10, type: pedestrian, behavior: parked, length_m: 0.6, width_m: 0.6,
     pose: {center: [16.5, 16.8], heading_deg: 180}}
  - {id: 11, type: pedestrian, behavior: parked, length_m: 0.6, width_m: 0.6,
     pose: {center: [-16.2, 17.2], heading_deg: 0}}
  - id: 12
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[10.65, -45], [10.65, -20]]}
    speed_mps: 1.4
  - id: 13
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[-40, 10.65], [-20, 10.65]]}
    speed_mps: 1.2
  # A cyclist riding away on the east arm.
  - id: 14
    type: cyclist
    behavior: drive
    length_m: 1.8
    width_m: 0.7
    route: {lanes: [east_out_1]}
    start_s: 8
    speed_mps: 5
expectations:
  no_collision: true
  min_progress_m: 20
