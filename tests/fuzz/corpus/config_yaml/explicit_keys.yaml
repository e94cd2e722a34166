? robot
: {radius: 0.2, ? padding : 0.05}
markers: &m {count: 9}
proposer: {seed: 2}
