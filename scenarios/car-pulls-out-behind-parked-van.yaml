# A car pulls out of a kerb-side space into the ego's lane, hidden by a van parked behind it.
name: car-pulls-out-behind-parked-van
description: >-
  A car parked in front of a tall van pulls out of its space into the ego's lane at walking
  pace; the van hides it from the ego until the car is already half in the lane.
layout:
  kind: straight
  crosswalks: false
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 34          # x = -36
  speed_mps: 9
agents:
  # The van (6 m, 2.2 m wide) right behind the car's space.
  - {id: 1, type: vehicle, behavior: parked, length_m: 6.0, width_m: 2.2,
     pose: {center: [-1, -4.6], heading_deg: 0}}
  # The car: leaves its space at x = 5.5 along a gentle S-curve into east_1 (y = -1.75).
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.85
    route:
      points: [[5.5, -4.7], [7.5, -4.55], [9.5, -3.9], [11.5, -2.8], [13.5, -2.0], [16, -1.75],
               [70, -1.75]]
    speed_mps: 4
    start_time_s: 1.6
    idm: {time_headway_s: 1.5, min_gap_m: 2.0, max_accel_mps2: 1.2, comfort_decel_mps2: 2.0,
          exponent: 4}
  # More parked cars along both kerbs.
  - {id: 3, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [-8, -4.7], heading_deg: 0}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [-14.5, -4.7], heading_deg: 0}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [18, -4.7], heading_deg: 0}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [0, 4.7], heading_deg: 180}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.9,
     pose: {center: [12, 4.7], heading_deg: 180}}
expectations:
  no_collision: true
  min_progress_m: 15
