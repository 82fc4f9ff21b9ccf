# Baseline 2 of section 4: learnt verbal actions with hand-coded non-verbal ones.
experiment: museum_guide_handcoded   # the run's name
env:
  domain: ../domains/museum_guide.yaml   # the domain file, relative to this one
  sim: ../sim/museum_guide_users.yaml   # the simulator file
  users: fixed   # one user per run (each seed its own); per_episode: a new user every episode
  max_steps: 200   # cap on a dialogue's exchanges
agent:
  kind: tabular   # tabular (HSMQ-learning) or neural
  nonverbal: handcoded   # joint, verbal_only, handcoded or oracle
  handcoded: ../baselines/museum_guide_handcoded_gestures.yaml   # the gesture of each verbal act
  tabular:
    gamma: 0.99   # discount per primitive step (SMDP: gamma^tau over a child's tau steps)
    epsilon: 0.01   # exploration rate
    initial_q: 0.01   # every Q value before its first update
    alpha_schedule: visits   # alpha = 100 / (100 + visits of (s, a)): docs/learning.md
train:
  episodes: 5000   # dialogues to train on
  seed: 0   # the run's seed (hmarl train --seed S)
  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the last)
  keep_checkpoints: 3   # checkpoints kept
  log_every: 50   # at most this many episodes per TensorBoard point
