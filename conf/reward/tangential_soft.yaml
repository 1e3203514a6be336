# |sin a| / (|R - r| + 1 / cap): tangential with a soft cap. Far from the ring it is
# the tangential 1 / |R - r|; on the ring it reaches cap, and it keeps rising all the
# way in, so the policy is paid for precision below 1 / cap metres.
defaults:
  - /schema/reward@_here_: tangential_soft
  - _self_

kind: tangential_soft
cap: 10.0
