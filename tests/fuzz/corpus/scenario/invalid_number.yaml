name: bad-type
layout: {kind: straight}
ego: {id: 0, route: {lanes: [east_1]}, speed_mps: fast}
