# The Quiz of one round of one question, a user study's length (configs/domains/quiz_short.yaml). Baseline 2
# of section 4: learnt verbal actions with hand-coded non-verbal ones.
experiment: quiz_short_handcoded
env:
  domain: ../domains/quiz_short.yaml
  sim: ../sim/quiz_users.yaml
  users: fixed          # one user per run (each seed its own), as in the paper's per-user adaptation
  max_steps: 200
agent:
  kind: tabular
  nonverbal: handcoded
  handcoded: ../baselines/quiz_handcoded_gestures.yaml
  tabular:
    gamma: 0.99           # Figure 2's settings
    epsilon: 0.01
    initial_q: 0.01
    alpha_schedule: visits   # alpha = 100 / (100 + tau), tau = the earlier updates of the same (s, a): docs/learning.md
train:
  episodes: 10000
  seed: 0
  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the last)
  keep_checkpoints: 3
  log_every: 50            # at most this many episodes per TensorBoard point
