name: unknown
layout: {kind: straight, lanes: 3}
ego: {id: 0, route: {points: [[0, 0], [0, 0]]}, speed_mps: 5, start_s: -1}
