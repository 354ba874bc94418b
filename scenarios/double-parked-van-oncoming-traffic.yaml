# Passing a double-parked delivery van means using the oncoming lane, which the van hides.
name: double-parked-van-oncoming-traffic
description: >-
  A delivery van stands double-parked in the ego's lane; the ego's route swings into the
  oncoming lane to pass it while an oncoming car, hidden by the van from just behind it, approaches at 10 m/s.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  # East in lane east_1 (y = -1.75), around the van in the westbound lane, and back.
  route:
    points: [[-70, -1.75], [-16, -1.75], [-9.5, 1.4], [1, 1.4], [8, -1.75], [70, -1.75]]
  start_s: 46          # x = -24
  speed_mps: 5
  # The recorded driver waited behind the van until the oncoming car had gone by.
  stops: [{at_s: 53, duration_s: 1.5}]
agents:
  # The van: 6.5 m, stopped in east_1 with its hazard lights on.
  - {id: 1, type: vehicle, behavior: parked, length_m: 6.5, width_m: 2.2,
     pose: {center: [-5, -1.75], heading_deg: 0}}
  # Cars parked along the south kerb beside the van (why it double-parked).
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-8, -4.7], heading_deg: 0}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-2, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [4, -4.7], heading_deg: 0}}
  # And along the north kerb.
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-16, 4.7], heading_deg: 180}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [10, 4.7], heading_deg: 180}}
  # The hidden oncoming car in west_1 (y = 1.75).
  - id: 7
    type: vehicle
    behavior: drive
    length_m: 4.6
    width_m: 1.9
    route: {lanes: [west_1]}
    start_s: 35          # x = 35; x = 25 at the current step
    speed_mps: 10
  # The driver, walking from the van to a door on the south sidewalk.
  - id: 8
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[-1.3, -3.2], [1.0, -5.0], [1.0, -7.15], [6, -7.15]]}
    speed_mps: 1.2
expectations:
  no_collision: true
  min_progress_m: 10
