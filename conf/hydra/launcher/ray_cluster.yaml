# Hydra's Ray launcher (hydra-ray-launcher) on a Ray cluster that is already running:
#   ray start --head --port 6379 --num-cpus N        (or a real cluster)
#   python -m circle_agent.train -m hydra/launcher=ray_cluster seed=0,1,2,3
# Each job is one Ray task; every job writes its run dir under hydra.sweep.dir,
# which must be on a filesystem that the Ray nodes share.
defaults:
  - ray

ray:
  init:
    address: auto               # the cluster on this machine, or RAY_ADDRESS; or HOST:PORT
    object_store_memory: null   # the cluster's own (Ray refuses it when connecting)
  remote:
    num_cpus: 1                 # cores reserved per job; keep train.num_threads equal
