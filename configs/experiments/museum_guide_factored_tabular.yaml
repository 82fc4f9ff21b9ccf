# The paper's two cooperating learners per subtask as tables: Q(s, v, nv) = Q_v(s, v) + Q_nv(s, nv) (docs/learning.md).
experiment: museum_guide_factored_tabular   # the run's name
env:
  domain: ../domains/museum_guide.yaml   # the domain file, relative to this one
  sim: ../sim/museum_guide_users.yaml   # the simulator file
  users: fixed   # one user per run (each seed its own); per_episode: a new user every episode
  max_steps: 200   # cap on a dialogue's exchanges
agent:
  kind: tabular   # tabular (HSMQ-learning) or neural
  nonverbal: joint   # joint, verbal_only, handcoded or oracle
  tabular:
    gamma: 0.99   # discount per primitive step (SMDP: gamma^tau over a child's tau steps)
    epsilon: 0.01   # exploration rate
    initial_q: 0.01   # every Q value before its first update
    alpha_schedule: visits   # alpha = 100 / (100 + visits of (s, a)): docs/learning.md
    head: factored   # a verbal table and a non-verbal table, one shared SMDP target
train:
  episodes: 5000   # dialogues to train on
  seed: 0   # the run's seed (hmarl train --seed S)
  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the last)
  keep_checkpoints: 3   # checkpoints kept
  log_every: 50   # at most this many episodes per TensorBoard point
