scene:
  scenario_id: womd-4f2a
  timestamps_s: [0, 0.1, 0.2]
  current_index: 1
  sdc_index: 0
  tracks:
    - id: 17
      type: vehicle
      states:
        - [0, -1.75, 0, 8, 0, 4.8, 2, true]
        - [0.8, -1.75, 0, 8, 0, 4.8, 2, true]
        - [0, 0, 0, 0, 0, 0, 0, false]
  map_features:
    - id: 1
      type: lane
      speed_limit_mps: 13.9
      points:
        - [-70, -1.75]
        - [70, -1.75]
  goal:
    position: [60, -1.75]
    tolerance_m: 2
    desired_speed_mps: 8
    route:
      - [0, -1.75]
      - [60, -1.75]
    regions:
      - [[55, -3.5], [65, -3.5], [65, 0], [55, 0]]
    has_position_goal: true
    time_window_s: [5, 6]
    orientation_range_rad: [-0.2, 0.2]
    speed_range_mps: [0, 3]
  tracks_to_predict: [0]
  objects_of_interest: [17]
