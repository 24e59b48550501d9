time: {duration: !!str 0.5}
trials: [{name: a, delta_T: [0.01, 0, 0]}]
