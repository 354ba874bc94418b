name: every-key
description: "Stops, IDM parameters, an obstacle and every optional key."
layout:
  kind: straight
  lanes_per_direction: 2
  lane_width_m: 3.5
  parking_lanes: true
  parking_lane_width_m: 2.4
  sidewalk_width_m: 2.5
  arm_length_m: 60
  speed_limit_mps: 13.9
  buildings: true
  building_setback_m: 0.5
  building_depth_m: 12
  crosswalks: true
obstacles:
  - {name: wall, center: [10, -9], heading_rad: 0, length_m: 6, width_m: 0.5}
ego:
  id: 0
  length_m: 4.5
  width_m: 1.9
  route: {lanes: [east_1]}
  start_s: 20
  speed_mps: 8
  goal_s: 100
  goal_tolerance_m: 2
  stops:
    - {at_s: 50, duration_s: 1.5}
agents:
  - id: 1
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.9
    route: {lanes: [east_2]}
    start_s: 30
    speed_mps: 9
    start_time_s: 0.5
    stops:
      - {at_s: 60, duration_s: .inf}
    idm: {time_headway_s: 1.5, min_gap_m: 2, max_accel_mps2: 1.5, comfort_decel_mps2: 2, exponent: 4}
  - id: 2
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[5, -12], [5, 12]]}
    start_s: 0
    speed_mps: 1.4
    start_time_s: 2
    stops:
      - {at_s: 4, duration_s: 1}
  - {id: 3, type: cyclist, behavior: parked, length_m: 1.8, width_m: 0.6,
     pose: {center: [-10, -6], heading_rad: 0.1}}
expectations:
  no_collision: true
  min_progress_m: 10
  max_time_to_goal_s: 9
  min_clearance_m: 0.5
  predictors: [none, oracle]
