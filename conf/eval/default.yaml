# Greedy rollouts from the origin every `interval` frames and at the end.
defaults:
  - /schema/eval@_here_: eval
  - _self_

interval: 5000
steps: 2000
rollout: mujoco                   # mujoco: step the physics directly | torchrl: env.rollout (same path, slower)
window_start: 500                 # metrics use steps 500..end
circling_max_radius_error: 0.25   # circling: mean |r - R| <= 0.25 m ...
circling_min_laps: 1.0            # ... and at least one lap around the origin
precise_max_radius_error: 0.02    # a precise circle (studies: frames_to_precise)
overlap_frames: 2560              # evaluate in a forked copy of the run while it trains on (null: between batches)
video: false                      # true: a GIF of the final evaluation (needs MUJOCO_GL=osmesa or egl)
video_every: 10                   # render every 10th step
video_width: 480                  # pixels, 64-1920
video_height: 480
