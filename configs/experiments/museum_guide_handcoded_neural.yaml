# Baseline 2 of section 4 with the neural learner: learnt verbal actions with hand-coded non-verbal ones.
experiment: museum_guide_handcoded_neural   # the run's name
env:
  domain: ../domains/museum_guide.yaml   # the domain file, relative to this one
  sim: ../sim/museum_guide_users.yaml   # the simulator file
  users: fixed   # one user per run (each seed its own); per_episode: a new user every episode
  max_steps: 200   # cap on a dialogue's exchanges
agent:
  kind: neural   # tabular (HSMQ-learning) or neural
  nonverbal: handcoded   # joint, verbal_only, handcoded or oracle
  handcoded: ../baselines/museum_guide_handcoded_gestures.yaml   # the gesture of each verbal act
  neural:
    gamma: 0.99   # discount per primitive step
    encoding: one_hot   # a one-hot code per variable of the subtask's state
    hidden: [64]   # hidden layer widths
    head: factored   # Q(s, v, nv) = Q_v(s, v) + Q_nv(s, nv)
    optimizer: adam   # adam or sgd
    lr: 0.001   # learning rate
    batch_size: 64   # transitions per update
    buffer_size: 50000   # replay buffer, per subtask
    learning_starts: 500   # transitions stored before the first update
    update_every: 4   # transitions between updates
    target: soft   # a Polyak-averaged target network
    target_rate: 0.01   # its rate
    epsilon: 0.01   # exploration rate
train:
  episodes: 5000   # dialogues to train on
  seed: 0   # the run's seed (hmarl train --seed S)
  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the last)
  keep_checkpoints: 3   # checkpoints kept
  log_every: 50   # at most this many episodes per TensorBoard point
