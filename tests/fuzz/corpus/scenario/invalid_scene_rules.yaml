scene:
  scenario_id: s
  timestamps_s: [0, 0.1, 0.1]
  current_index: 5
  sdc_index: 1
  tracks:
    - {id: 1, type: vehicle, states: [[0, 0, 0, 0, 0, 4, 2, true], [0, 0, 0, 0, 0, -4, 2, true]]}
