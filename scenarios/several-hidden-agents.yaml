# Three hidden agents at once behind parked cars and a building corner on both sides.
name: several-hidden-agents
description: >-
  On a street lined with parked cars a pedestrian steps out from the right, a child runs out
  from the left and a cyclist leaves an alley, all hidden from the ego at the current step.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 35          # x = -35
  speed_mps: 8.5
agents:
  # South kerb (y = -4.7): a gap at x = 5.2 between the cars at 3 and 7.5.
  - {id: 1, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-9.5, -4.7], heading_deg: 0}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 5.2, width_m: 2.1,
     pose: {center: [-3.5, -4.65], heading_deg: 0}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [3, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [7.5, -4.75], heading_deg: 0}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [14, -4.7], heading_deg: 0}}
  # North kerb (y = 4.7, nose west): a gap at x = 14.
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [2, 4.7], heading_deg: 180}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 5.0, width_m: 2.0,
     pose: {center: [8, 4.65], heading_deg: 180}}
  - {id: 8, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [17.5, 4.7], heading_deg: 180}}
  # The pedestrian from the south sidewalk through the gap at x = 5.2.
  - id: 10
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[5.2, -7.15], [5.2, 7.15]]}
    speed_mps: 1.5
    start_time_s: 0.6
  # The child running south from the north sidewalk through the gap at x = 13.6.
  - id: 11
    type: pedestrian
    behavior: walk
    length_m: 0.4
    width_m: 0.4
    route: {points: [[13.6, 7.6], [13.6, -7.15]]}
    speed_mps: 2.8
    start_time_s: 1.8
  # The cyclist coming north out of the alley at x in [-4, 0], through the gap between the
  # parked cars at -3.5 and 3 and then east along the ego's lane.
  - id: 12
    type: cyclist
    behavior: drive
    length_m: 1.8
    width_m: 0.7
    route: {points: [[-0.5, -18], [-0.5, -6.2], [0, -4.7], [1.2, -3.0], [4, -2.3], [60, -2.3]]}
    speed_mps: 4
expectations:
  no_collision: true
  min_progress_m: 15
