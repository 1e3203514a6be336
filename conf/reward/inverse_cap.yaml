# Report Fig. 3b: the same family with another cap (its value is not legible in
# the report's text); set it with reward.cap=...
defaults:
  - /schema/reward@_here_: inverse
  - _self_

cap: 5.0
floor: 0.0
