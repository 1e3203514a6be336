# tangential_soft times max(0, 1 - turn_cost * omega^2), omega the yaw rate reached
# (rad/s): holding the ring by weaving between large left and right turns costs a share
# of the reward; the circle's own turn (0.1 rad/s) costs turn_cost / 100 of it.
defaults:
  - /schema/reward@_here_: tangential_smooth
  - _self_

kind: tangential_smooth
cap: 10.0
turn_cost: 0.5
