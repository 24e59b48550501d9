time: {duration: 0.1}
campaign: {trials_per_controller: 2}
trials: [{name: tip_00, delta_T: [0, 0, 0]}]
