# min(1 / |R - r|, cap) times |sin a|, a the angle between position and
# velocity: paid only for driving along the circle, not across or in place.
defaults:
  - /schema/reward@_here_: tangential
  - _self_

kind: tangential
cap: 10.0
floor: 0.0
