# The dm_control TurtleBot3-sized robot (circle_agent/tasks/turtlebot/).
defaults:
  - /schema/env@_here_: turtlebot
  - _self_

linear_speed: 0.3        # m/s, constant; the R = 3 m circle needs omega = 0.1 rad/s
omega_min: -1.0          # rad/s, the report's action range
omega_max: 1.0
n_actions: 21            # grid -1.0, -0.9, ..., 1.0
radius: 3.0              # target circle around the origin (m)
arena_half_width: 10.0   # leaving [-10, 10]^2 terminates the episode
control_timestep: 0.1    # s per action
physics_timestep: 0.01   # s per MuJoCo step (10 substeps per action)
max_steps: 500           # training episode length (the report used 5000)
random_heading: true     # training episodes start with a random heading (false: facing +x)
start_radius: 6.0        # ... at a uniform point of this disc (0: at the origin)
num_robots: 32           # robots driving at once in one MuJoCo model (1: DMControlWrapper)
obs: xy_heading          # xy (the report) | xy_heading (adds cos, sin of heading)
                         # | xy_history (the last `history` positions, no heading)
                         # | xy_displacement (position, step from the last one over v*dt)
                         # | xy_heading_history (the last `history` positions and headings)
history: 4               # frames the policy sees with obs=xy_history or xy_heading_history
                         # (torchrl CatFrames)
position_scale: ${.radius}  # the policy sees x / position_scale, y / position_scale (m)
randomize:               # domain randomisation of the training robots (null: off), drawn per
  position_noise: null   # robot and episode up to: the sensed position's noise std (m),
  heading_noise: null    # the sensed heading's (rad), a drift of the sensed position
  drift: null            # (m per 1000 steps), a delay (control steps), a speed factor
  delay: null            # 1 +- speed_error, a turn factor 1 +- slip, and per-step omega
  speed_error: null      # noise slip_noise (rad/s); evaluations are never perturbed
  slip: null
  slip_noise: null
