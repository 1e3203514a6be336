# A circle drawn per robot per episode: radius uniform in [radius_min, radius_max],
# centre uniform where the whole circle stays margin metres inside the arena.
# radius and center are the circle the greedy evaluation drives.
defaults:
  - /schema/goal@_here_: random
  - _self_

kind: random
radius: null             # m; null: env.radius
center: [0.0, 0.0]       # m
radius_min: 1.0
radius_max: 5.0
margin: 1.0
in_observation: true     # the policy sees (position - centre) / R, heading, R / env.position_scale
held_out:                # evaluated once each at the end of a run (summary.json: held_out)
  - [1.5, 0.0, 0.0]      # [R, cx, cy] (m): radii 1.5, 2.5, 3.5, 4.5, two off-centre
  - [2.5, 2.0, -2.0]
  - [3.5, 0.0, 0.0]
  - [4.5, -2.0, 2.0]
  - [5.5, 0.0, 0.0]      # outside the draws (extrapolation): wider than radius_max ...
  - [0.75, 3.0, 3.0]     # ... and tighter than radius_min (omega 0.4 rad/s)
held_out_margin: 0.25    # m: no drawn or relabelled circle within 0.25 m of one of them in R, cx and cy
