# One commanded circle for every episode: today's task, env.radius about the origin.
defaults:
  - /schema/goal@_here_: fixed
  - _self_

kind: fixed
radius: null             # m; null: env.radius
center: [0.0, 0.0]       # m
in_observation: false    # the policy sees the position over env.position_scale, as always
held_out: []             # circles [R, cx, cy] evaluated once each at the end of a run
