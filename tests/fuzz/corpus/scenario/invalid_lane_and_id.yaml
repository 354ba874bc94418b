name: bad-lane
layout: {kind: t-junction}
ego: {id: 0, route: {lanes: [north_9]}, speed_mps: 5}
agents:
  - {id: 0, type: truck, behavior: parked, length_m: 4, width_m: 2, pose: {center: [0, 0]}}
