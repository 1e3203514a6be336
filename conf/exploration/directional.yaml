# Report Sec. 3.2.1, "directional bias": when epsilon fires, omega is drawn
# only from one turning direction (sign 1: omega in [0, 1] rad/s).
defaults:
  - /schema/exploration@_here_: directional
  - _self_

profile: exponential
eps_init: 1.0
eps_end: 0.05
episodes: 100
sign: 1
