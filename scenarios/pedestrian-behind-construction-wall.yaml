# A construction site fence along the kerb hides a pedestrian who walks round its end.
name: pedestrian-behind-construction-wall
description: >-
  A 12 m construction fence takes up the parking lane; a pedestrian walking along the sidewalk
  behind it turns at its end and crosses the road without looking.
layout:
  kind: straight
  crosswalks: false
obstacles:
  # Fence and site containers in the south parking lane (y in [-5.9, -3.5]).
  - {name: construction fence, center: [0, -4.7], heading_deg: 0, length_m: 12, width_m: 2.4}
  - {name: site container, center: [-9.5, -4.8], heading_deg: 0, length_m: 6.1, width_m: 2.2}
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 38          # x = -32
  speed_mps: 8
agents:
  # The pedestrian: east along the sidewalk behind the fence, then north across at x = 7.2.
  - id: 1
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[4.6, -7.15], [7.2, -7.15], [7.2, 7.15]]}
    speed_mps: 1.5
  # A worker standing inside the site (always hidden, never in the way).
  - {id: 2, type: pedestrian, behavior: parked, length_m: 0.6, width_m: 0.6,
     pose: {center: [-2, -7.3], heading_deg: 90}}
  # Parked cars beyond the site.
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [12, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-6, 4.7], heading_deg: 180}}
  # Oncoming traffic.
  - id: 5
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [west_1]}
    start_s: 30
    speed_mps: 9
expectations:
  no_collision: true
  min_progress_m: 20
