# ${about}
experiment: ${experiment}   # the run's name
env:
  domain: ${domain}   # the domain file, relative to this one
  sim: ${sim}   # the simulator file
  users: fixed   # one user per run (each seed its own); per_episode: a new user every episode
  max_steps: 200   # cap on a dialogue's exchanges
agent:
  kind: ${kind}   # tabular (HSMQ-learning) or neural
  nonverbal: ${nonverbal}   # joint, verbal_only, handcoded or oracle
${agent}train:
  episodes: 5000   # dialogues to train on
  seed: 0   # the run's seed (hmarl train --seed S)
  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the last)
  keep_checkpoints: 3   # checkpoints kept
  log_every: 50   # at most this many episodes per TensorBoard point
