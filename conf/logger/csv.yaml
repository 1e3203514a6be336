# torchrl CSVLogger: one CSV per metric under <run dir>/csv/.
defaults:
  - /schema/logger@_here_: csv
  - _self_

kind: csv
