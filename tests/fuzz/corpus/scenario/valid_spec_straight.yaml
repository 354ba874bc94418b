name: cyclist-behind-parked-van
description: >-
  A cyclist leaves an alley between two buildings and crosses the road; a van parked next to the
  alley mouth hides them from the ego until they are half a second from its lane.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 30
  speed_mps: 9
agents:
  - {id: 1, type: vehicle, behavior: parked, length_m: 6.0, width_m: 2.1,
     pose: {center: [-6.6, -4.65], heading_deg: 0}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-13.5, -4.7], heading_deg: 0}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [3.5, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-20, -4.7], heading_deg: 0}}
  - id: 10
    type: cyclist
    behavior: drive
    length_m: 1.8
    width_m: 0.7
    route: {points: [[-2, -19.7], [-2, 16]]}
    speed_mps: 4.5
  - id: 11
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [west_1]}
    start_s: 70
    speed_mps: 9
expectations:
  no_collision: true
  min_progress_m: 20
