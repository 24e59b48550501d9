time: {duration: 1}
controller: {type: "a\nb\x01"}
trials: [{name: "xÿ", delta_T: [0, 0, 0]}]
