# Fewer frames, and fewer seconds, to the first circling evaluation (issue 17): the default
# config and one candidate change at a time (python -m circle_agent.study frames). Each arm
# is compared with the default by IQM frames to circling and the probability of
# improvement; a default changes only on a 10-seed comparison. Runs stop at their first
# circling evaluation. An update's time is mostly per-operation overhead: one of 512 samples
# took 1.2x one of 256 here, one of 1,024 1.8x; so the batch arms, fewer and larger updates
# per frame, spend 0.6x and 0.45x the default's update time per frame. Arms that are
# clearly worse after 5 seeds stop there. The screen ran on the one-step default of its day,
# which loss.n_steps=1 below pins: `default` is that config (the default since has 5-step
# returns, the n_step_5 arm, from this screen), and every arm reproduces as it ran.
seeds: 10
reference: default
# reward=tangential optim.ema=null network.layer_norm=null optim.lr_end=null: the default
# these rows were measured on (until 2026-12-21)
overrides: [train.stop_when=circling, loss.n_steps=1, reward=tangential, optim.ema=null, network.layer_norm=null,
            optim.lr_end=null]
arms:
  default: []
  n_step_3: [loss.n_steps=3]                             # 3-step returns (MultiStepTransform)
  anneal_25k: [exploration.annealing_frames=25000]       # epsilon 1 -> 0.05 in 25k frames, not 50k
  n_step_5: [loss.n_steps=5]
  batch_512_updates_16: {overrides: [replay_buffer.batch_size=512, optim.updates_per_batch=16], seeds: 5}
  n_step_8: [loss.n_steps=8]
  n_step_5_anneal_25k: [loss.n_steps=5, exploration.annealing_frames=25000]
  prioritized: [replay_buffer=prioritized]               # proportional prioritized replay
  eval_2500: [eval.interval=2500]                        # evaluations twice as often
  tau_0.05: [loss.tau=0.05]                              # faster soft target updates
  batch_1024_updates_8: {overrides: [replay_buffer.batch_size=1024, optim.updates_per_batch=8], seeds: 5}
  n_step_3_anneal_25k: [loss.n_steps=3, exploration.annealing_frames=25000]
# Second round: n-step 5, the best single change, with one more change at a time (compare
# them with n_step_5: study.arms=[n_step_5,...] makes the first arm the reference).
  n_step_5_perlin: [loss.n_steps=5, exploration=perlin, exploration.episodes=3]   # Perlin-noise omegas
  n_step_5_inverse_cap2_floor: [loss.n_steps=5, reward=inverse_cap2_floor]        # the report's final reward
  n_step_5_tau_0.05: [loss.n_steps=5, loss.tau=0.05]
  n_step_5_gamma_0.95: [loss.n_steps=5, loss.gamma=0.95]
# Third round: the candidates of issue 17 left (compare with n_step_5; README: updates_64
# and cells_256 over 10 seeds, lr_decay a 5-seed screen).
  n_step_5_lr_decay: [loss.n_steps=5, optim.lr=0.01, optim.lr_end=0.001, optim.lr_decay_frames=50000]
  n_step_5_cells_256: [loss.n_steps=5, "network.num_cells=[256,256]"]   # a wider Q network
  n_step_5_updates_64: [loss.n_steps=5, optim.updates_per_batch=64]     # twice the updates per frame
# Fourth round (compare with n_step_5): the best frames change with the report's final
# reward, and half the updates per frame (the updates are most of a run's seconds).
  n_step_5_updates_64_cap2_floor: [loss.n_steps=5, optim.updates_per_batch=64, reward=inverse_cap2_floor]
  n_step_5_updates_16: [loss.n_steps=5, optim.updates_per_batch=16]     # half the updates per frame
# Fifth round: four times the updates per frame, for the frames-against-updates curve
# (16, 32, 64, 128 updates per 256-frame batch).
  n_step_5_updates_128: [loss.n_steps=5, optim.updates_per_batch=128]
# Sixth round: the two frames levers of rounds 4-5 together (128 updates per batch and the
# report's final reward), against the 35k-frame target.
  n_step_5_updates_128_cap2_floor: [loss.n_steps=5, optim.updates_per_batch=128, reward=inverse_cap2_floor]
