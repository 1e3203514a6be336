# Report Fig. 3c, its final choice: min(1 / |R - r|, 2), values below 0.3 set to 0.
defaults:
  - /schema/reward@_here_: inverse
  - _self_

cap: 2.0
floor: 0.3
