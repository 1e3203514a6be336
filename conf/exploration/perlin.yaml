# When epsilon fires, omega follows Perlin noise of the step count (one stream
# per robot and episode), snapped to the action grid: smooth random arcs.
defaults:
  - /schema/exploration@_here_: perlin
  - _self_

profile: exponential
eps_init: 1.0
eps_end: 0.05
episodes: 100
frequency: 0.05     # lattice cells per step: about one turn of direction every 20 steps (2 s)
amplitude: 1.5      # omega = clip(amplitude * noise, omega range)
