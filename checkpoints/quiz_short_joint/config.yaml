experiment: quiz_short_joint_tabular
env:
  domain: ../../configs/domains/quiz_short.yaml
  sim: ../../configs/sim/quiz_users.yaml
  users: fixed
  max_steps: 200
  reading:
    preferences: conventional
    user_gesture: preference
    imitation: reply
  sim_settings: {}
agent:
  kind: tabular
  nonverbal: joint
  handcoded: null
  tabular:
    gamma: 0.99
    epsilon: 0.01
    epsilon_start: 1.0
    epsilon_decay: 0
    initial_q: 0.01
    alpha_schedule: visits
    alpha_scale: 100.0
    alpha_power: 1.0
    alpha: 0.1
    head: joint
train:
  episodes: 10000
  seed: 0
  checkpoint_every: 1000
  keep_checkpoints: 1
  log_every: 50
