# cap * |sin a| / (1 + (e / width)^2), e the distance from the ring (m), a the angle
# between position and velocity: the cap on the ring, half of it width metres off.
defaults:
  - /schema/reward@_here_: tangential_lorentz
  - _self_

kind: tangential_lorentz
cap: 10.0
width: 0.1
