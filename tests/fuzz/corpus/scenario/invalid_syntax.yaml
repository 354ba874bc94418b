name: x
layout: {kind: straight
ego: [
