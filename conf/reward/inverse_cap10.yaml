# Report Fig. 3a: min(1 / |R - r|, 10).
defaults:
  - /schema/reward@_here_: inverse
  - _self_

cap: 10.0
floor: 0.0
