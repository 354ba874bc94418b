# A jaywalker threads through a queue of stopped oncoming traffic and steps into the ego's lane.
name: jaywalker-through-oncoming-queue
description: >-
  The westbound lanes of a four-lane street are jammed; a pedestrian crosses through the gaps
  in the queue and steps out in front of a box truck into the free eastbound lane of the ego.
layout:
  kind: straight
  lanes_per_direction: 2
  crosswalks: false
  # Lanes: east_1 y = -5.25, east_2 y = -1.75, west_2 y = 1.75, west_1 y = 5.25.
  # Parking lanes centred at y = -8.2 and 8.2; sidewalks y in +-[9.4, 11.9].
ego:
  id: 0
  route: {lanes: [east_2]}
  start_s: 36          # x = -34
  speed_mps: 10
agents:
  # The queue in west_2 (nose west): a box truck with a 4 m gap in front of it.
  - {id: 1, type: vehicle, behavior: parked, length_m: 8, width_m: 2.5,
     pose: {center: [2, 1.75], heading_deg: 180}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-8.5, 1.75], heading_deg: 180}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-15.2, 1.75], heading_deg: 180}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [9.5, 1.75], heading_deg: 180}}
  # The queue in west_1.
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-1, 5.25], heading_deg: 180}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.7, width_m: 1.9,
     pose: {center: [-8.3, 5.25], heading_deg: 180}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [5.5, 5.25], heading_deg: 180}}
  # Parked cars on the south kerb.
  - {id: 8, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-6, -8.2], heading_deg: 0}}
  - {id: 9, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [6, -8.2], heading_deg: 0}}
  # The jaywalker: straight south at x = -4 through both gaps, across the eastbound lanes.
  - id: 10
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[-4, 10.6], [-4, -10.6]]}
    start_s: 7.55
    speed_mps: 1.6
  # Free-flowing traffic in the kerb lane behind the ego.
  - id: 11
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [east_1]}
    start_s: 15
    speed_mps: 9
expectations:
  no_collision: true
  min_progress_m: 20
