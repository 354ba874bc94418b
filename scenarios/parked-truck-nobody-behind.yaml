# A big occluder with nothing behind it: the planner must not crawl past it for ever.
name: parked-truck-nobody-behind
description: >-
  A box truck and a row of cars parked along the kerb hide the sidewalk, but nobody is behind
  them; the ego should slow at most moderately and still reach its goal in time.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 40          # x = -30
  speed_mps: 8
  goal_s: 100          # x = 30, 52 m ahead of the ego at the current step
expectations:
  no_collision: true
  min_progress_m: 40
  max_time_to_goal_s: 8.0
agents:
  - {id: 1, type: vehicle, behavior: parked, length_m: 8.5, width_m: 2.5,
     pose: {center: [-4, -4.6], heading_deg: 0}}
  - {id: 2, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [3.5, -4.7], heading_deg: 0}}
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [9.5, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-14, -4.7], heading_deg: 0}}
  # Oncoming traffic, in plain view.
  - id: 5
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [west_1]}
    start_s: 50
    speed_mps: 9
  # A pedestrian on the far sidewalk, walking away from the road.
  - id: 6
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[12, 7.15], [40, 7.15]]}
    speed_mps: 1.3
