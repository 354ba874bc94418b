# Pulling out of a parking space while the car in the next space hides a car coming down the aisle.
name: parking-lot-exit-blocked-view
description: >-
  The ego pulls forward out of a parking space and turns left into the aisle; the SUV parked in
  the next space hides a car driving along the aisle towards the ego's exit point.
layout:
  kind: parking-lot
  parking_rows: 4
  spaces_per_row: 10
  space_width_m: 2.6
  space_length_m: 5.2
  aisle_width_m: 7.0
  # Spaces: x = -11.7 + 2.6 i (i = 0..9); rows centred at y = -14.8, -2.6, 2.6, 14.8.
  # Aisle 1 spans y in [-12.2, -5.2]: eastbound half y = -10.45, westbound half y = -6.95.
ego:
  id: 0
  length_m: 4.6
  width_m: 1.9
  # Backed into the space at x = 1.3 (row north of aisle 1), nose south; out, then left (east)
  # on a 3.5 m radius into the eastbound half of the aisle.
  route:
    points: [[1.3, -1.3], [1.3, -6.95], [1.419, -7.856], [1.769, -8.7], [2.325, -9.425],
             [3.05, -9.981], [3.894, -10.331], [4.8, -10.45], [16.5, -10.45]]
  start_s: 0
  speed_mps: 2.0
agents:
  # The SUV in the next space to the west: it hides the aisle west of the exit.
  - {id: 1, type: vehicle, behavior: parked, length_m: 4.9, width_m: 2.0,
     pose: {center: [-1.3, -2.75], heading_deg: 90}}
  # The car driving east along the aisle.
  - id: 2
    type: vehicle
    behavior: drive
    length_m: 4.5
    width_m: 1.85
    route: {lanes: [aisle_1_east]}
    start_s: 4
    speed_mps: 5
  # Other parked cars in the rows on both sides of the aisle.
  - {id: 3, type: vehicle, behavior: parked, length_m: 5.0, width_m: 2.1,
     pose: {center: [-3.9, -2.65], heading_deg: 90}}
  - {id: 4, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [3.9, -2.6], heading_deg: 90}}
  - {id: 5, type: vehicle, behavior: parked, length_m: 4.4, width_m: 1.8,
     pose: {center: [9.1, -2.6], heading_deg: -90}}
  - {id: 6, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-9.1, -2.6], heading_deg: 90}}
  - {id: 7, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-1.3, -14.8], heading_deg: -90}}
  - {id: 8, type: vehicle, behavior: parked, length_m: 4.6, width_m: 1.9,
     pose: {center: [9.1, -14.8], heading_deg: -90}}
  - {id: 9, type: vehicle, behavior: parked, length_m: 4.5, width_m: 1.85,
     pose: {center: [-6.5, -14.8], heading_deg: -90}}
  # A shopper walking back to the cars along the far row. She stops at x = 7, where the
  # recorded ego's turn clears her by 0.10 m (at x = 6 it cleared her by 3 mm with the ego's box
  # turned by whole chords, and touched her once its heading followed the arc; docs/simulation.md).
  - id: 10
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[14, -12.0], [7, -12.0]]}
    speed_mps: 1.2
expectations:
  no_collision: true
  min_progress_m: 5
