# The report's closing thought (Sec. 4): reward 1 only within a narrow band
# around the circle, 0 elsewhere.
defaults:
  - /schema/reward@_here_: sparse_band
  - _self_

band: 0.25   # metres on either side of the circle
