# A bus stopped in the kerb lane before a crosswalk hides a pedestrian crossing in front of it.
name: bus-at-crosswalk-pedestrian
description: >-
  On a two-lane-each-way street a 12 m bus has stopped in the kerb lane to let a pedestrian
  cross; the ego, in the inner lane, cannot see the pedestrian walking out in front of the bus.
layout:
  kind: straight
  lanes_per_direction: 2
  crosswalks: true     # crosswalk at x in [-2, 2]
ego:
  id: 0
  route: {lanes: [east_2]}   # inner eastbound lane, y = -1.75
  start_s: 38.5              # x = -31.5
  speed_mps: 8
agents:
  # The bus, stopped in the kerb lane (east_1, y = -5.25) with its nose 1 m before the crosswalk.
  - {id: 1, type: vehicle, behavior: parked, length_m: 12, width_m: 2.55,
     pose: {center: [-9, -5.25], heading_deg: 0}}
  # The pedestrian on the crosswalk, crossing northwards in front of the bus.
  - id: 2
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[0.5, -10.65], [0.5, 10.65]]}
    start_s: 3.8
    speed_mps: 1.4
  # Parked cars along the south kerb behind the bus.
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-25, -8.2], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-31, -8.2], heading_deg: 0}}
  # Westbound traffic waiting on the far side of the crosswalk.
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [6, 1.75], heading_deg: 180}}
  # Another pedestrian waiting at the north end of the crosswalk (visible).
  - {id: 6, type: pedestrian, behavior: parked, length_m: 0.6, width_m: 0.6,
     pose: {center: [-1, 10.4], heading_deg: -90}}
expectations:
  no_collision: true
  min_progress_m: 15
